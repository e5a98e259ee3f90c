"""The candump-style text line of one frame, with its decoded signals and E2E verdict.

    (0.010000) vcan0 0A0#9A01E8030000E803  WHEEL_SPEED_FRONT  e2e=OK state=INIT  COUNTER=1 ...

The first three fields are exactly ``candump -L``'s (timestamp in seconds with 6 decimals,
channel, ``ID#DATA`` with a 3-digit standard or 8-digit extended hex ID), so the line is also
a valid candump log line up to the double space. A signal's invalid raw prints ``invalid``.
"""

from __future__ import annotations

import can

from tools.inspect.decoder import Decoded

CAN_ERR_FLAG = 0x20000000
DEFAULT_CHANNEL = "can0"


def candump_field(msg: can.Message, channel: str | None = None) -> str:
    """``(timestamp) channel ID#DATA`` as candump -L writes it."""
    ch = channel or (msg.channel if isinstance(msg.channel, str) and msg.channel else None)
    if ch is None:
        ch = f"can{msg.channel}" if isinstance(msg.channel, int) else DEFAULT_CHANNEL
    ts = msg.timestamp or 0.0
    if msg.is_error_frame:
        return f"({ts:.6f}) {ch} {CAN_ERR_FLAG:08X}#"
    fid = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    body = "R" if msg.is_remote_frame else bytes(msg.data).hex().upper()
    return f"({ts:.6f}) {ch} {fid}#{body}"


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
    if dec.verdict is not None:
        parts.append(f"e2e={dec.verdict} state={dec.state}")
    if dec.error is not None:
        parts.append(f"undecodable: {dec.error}")
    else:
        parts.append(", ".join(f"{n}={format_value(v, u)}" for n, v, u in dec.signals))
    return "  ".join(p for p in parts if p)
