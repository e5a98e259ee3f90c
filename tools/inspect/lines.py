"""The candump-style text line of one frame, with its decoded signals and E2E verdict.

    (0.010000) vcan0 0A0#9A01E8030000E803  WHEEL_SPEED_FRONT  e2e=OK state=INIT  COUNTER=1 ...

The first three fields are exactly ``candump -L``'s (timestamp in seconds with 6 decimals,
channel, ``ID#DATA`` with a 3-digit standard or 8-digit extended hex ID, ``ID##FDATA`` for a
CAN FD frame with F its flags nibble: 1 bit-rate switch, 2 error state), so the line is also
a valid candump log line up to the double space. The channel is named as python-can's candump
writer names it (``vecu dump --log x.log`` writes the same): the message's channel, ``can<N>``
for a number, ``vcan0`` when the frame has none. A signal's invalid raw prints ``invalid``.
"""

from __future__ import annotations

import can

from vecu.tools.inspect.decoder import Decoded

CAN_ERR_FLAG = 0x20000000
DEFAULT_CHANNEL = "vcan0"  # python-can's CanutilsLogWriter default
CANFD_BRS = 0x01
CANFD_ESI = 0x02


def channel_name(msg: can.Message, default: str = DEFAULT_CHANNEL) -> str:
    """The channel as python-can's candump writer prints it."""
    ch = msg.channel if msg.channel not in (None, "") else default
    if isinstance(ch, int) or (isinstance(ch, str) and ch.isdigit()):
        return f"can{ch}"
    return str(ch)


def candump_field(msg: can.Message, channel: str | None = None) -> str:
    """``(timestamp) channel ID#DATA`` (``ID##FDATA`` for CAN FD) as candump -L writes it."""
    ch = channel or channel_name(msg)
    ts = msg.timestamp or 0.0
    if msg.is_error_frame:
        return f"({ts:.6f}) {ch} {CAN_ERR_FLAG:08X}#"
    fid = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    if msg.is_remote_frame:
        return f"({ts:.6f}) {ch} {fid}#R"
    data = bytes(msg.data).hex().upper()
    if msg.is_fd:
        flags = (CANFD_BRS if msg.bitrate_switch else 0) | (
            CANFD_ESI if msg.error_state_indicator else 0
        )
        return f"({ts:.6f}) {ch} {fid}##{flags:X}{data}"
    return f"({ts:.6f}) {ch} {fid}#{data}"


def format_value(v: float | None, unit: str) -> str:
    if v is None:
        return "invalid"
    text = f"{v:.6g}"
    return f"{text} {unit}" if unit else text


def format_line(msg: can.Message, dec: Decoded, channel: str | None = None) -> str:
    parts = [candump_field(msg, channel)]
    if dec.name is None:
        return parts[0]
    parts.append(dec.name)
    if dec.note is not None:
        parts.append(dec.note)
    if dec.verdict is not None:
        parts.append(f"e2e={dec.verdict} state={dec.state}")
    if dec.error is not None:
        parts.append(f"undecodable: {dec.error}")
    else:
        parts.append(", ".join(f"{n}={format_value(v, u)}" for n, v, u in dec.signals))
    return "  ".join(p for p in parts if p)
