"""Per-frame decoding for the inspection tools: signal values (cantools) and the E2E verdict.

For each received frame ``FrameDecoder.decode(msg, t_ns)`` returns a ``Decoded``:
    name      message name in the DBC, None for an ID the DBC does not know
    signals   (signal, physical value or None for the signal's invalid raw, unit), in the
              DBC's order; the CRC byte is left out (the verdict covers it)
    verdict   E2E verdict of this frame for a message with the E2E header (``RESULT_NAMES``:
              OK, REPEATED, WRONGSEQUENCE, OKSOMELOST, ERROR, BAD_LENGTH, OUT_OF_RANGE)
    state     the message's E2E state machine after the frame (NODATA/INIT/VALID/INVALID)
    note      why the ECU would not take the frame at all (a CAN FD frame: the contract is
              classic CAN), None otherwise
The verdict comes from a per-message receiver state (``ecu.com.codec.Codec.decode``, the very
check the ECU runs), so a dump judges counters in sequence as the ECU would; a frame the ECU
ignores before any check (CAN FD) gets no verdict and leaves the state alone. A user's DBC that
the fast codec cannot lay out (big-endian or multiplexed signals) still decodes with cantools;
its frames just carry no verdict. Two DBC files that define the same frame ID are refused
(``ConfigError`` naming the ID and both files): either decode would be wrong for the other.
Slow path (allocates per frame): tools only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.ecu.com import e2e
from vecu.ecu.com.codec import Codec, load_database
from vecu.ecu.com.kernels import RESULT_NAMES
from vecu.ecu.com.layout import KIND_CRC, M_E2E, S_HAS_INVALID, S_INVALID, S_KIND


@dataclass
class Decoded:
    name: str | None
    signals: list[tuple[str, float | None, str]]
    verdict: str | None = None
    state: str | None = None
    error: str | None = None  # cantools could not decode the payload (e.g. too short)
    note: str | None = None  # the ECU ignores this frame before any check, and why


MAX_STANDARD_ID = 0x7FF  # 11-bit identifiers
MAX_EXTENDED_ID = 0x1FFFFFFF  # 29-bit identifiers
FD_NOTE = "CAN FD frame, ignored by the ECU (the contract is classic CAN)"


def check_unique_ids(paths: list[str | Path]) -> None:
    """``ConfigError`` when two of the DBC files define the same frame ID."""
    seen: dict[tuple[int, bool], tuple[str, Path]] = {}
    for p in paths:
        for m in load_database([p]).messages:
            key = (m.frame_id, m.is_extended_frame)
            other = seen.get(key)
            if other is not None and other[1] != Path(p):
                fid = f"0x{m.frame_id:08X}" if m.is_extended_frame else f"0x{m.frame_id:03X}"
                raise ConfigError(
                    f"frame ID {fid} is defined in both {other[1]} ({other[0]}) and {p} "
                    f"({m.name}); give only one of these files to --dbc"
                )
            seen.setdefault(key, (m.name, Path(p)))


class FrameDecoder:
    """Decode frames of the given DBC files (default: the shipped vecu DBCs)."""

    def __init__(self, dbc_paths: list[str | Path] | None = None) -> None:
        paths = list(dbc_paths) if dbc_paths else dbc.all_paths()
        if len(paths) > 1:
            check_unique_ids(paths)
        self.db = load_database(paths)
        try:
            self.codec: Codec | None = Codec(self.db, require_cycle_time=False)
        except ConfigError:
            self.codec = None
        self._by_id = {m.frame_id: m for m in self.db.messages if not m.is_extended_frame}
        self._by_xid = {m.frame_id: m for m in self.db.messages if m.is_extended_frame}
        self._names = {m.name: m for m in self.db.messages}

    def message_id(self, name_or_id: str) -> tuple[int, bool] | None:
        """(frame ID, extended) for a message name or a hex ID (0x0A0 or 0A0) of at most 29
        bits; None if neither."""
        m = self._names.get(name_or_id)
        if m is not None:
            return m.frame_id, m.is_extended_frame
        text = name_or_id.strip()
        digits = text[2:] if text.lower().startswith("0x") else text
        if not digits or not all(c in "0123456789abcdefABCDEF" for c in digits):
            return None  # int() would take "-1", "+5", "1_0" and other digits
        fid = int(digits, 16)
        return (fid, fid > MAX_STANDARD_ID) if fid <= MAX_EXTENDED_ID else None

    def message_name(self, msg: can.Message) -> str | None:
        m = self._lookup(msg)
        return m.name if m is not None else None

    def _lookup(self, msg: can.Message):
        table = self._by_xid if msg.is_extended_id else self._by_id
        return table.get(msg.arbitration_id)

    def decode(self, msg: can.Message, t_ns: int = 0) -> Decoded:
        m = self._lookup(msg)
        if m is None or msg.is_error_frame or msg.is_remote_frame:
            return Decoded(None, [])
        out = Decoded(m.name, [])
        data = bytes(msg.data)
        mi = -1
        if msg.is_fd:
            out.note = FD_NOTE  # the ECU drops it before the E2E check: no verdict, no state
        elif self.codec is not None and not msg.is_extended_id:
            mi = self.codec.index_of_id(msg.arbitration_id)
        if mi >= 0 and self.codec.layout.msg_i[mi, M_E2E]:
            # a writable uint8 array: the signature the ECU's own calls compiled (numba cache)
            r = self.codec.decode(mi, np.frombuffer(bytearray(data), dtype=np.uint8), t_ns)
            out.verdict = RESULT_NAMES[r]
            out.state = e2e.STATE_NAMES[int(self.codec.rx[mi, e2e.RX_SM_STATE])]
        try:
            raw = m.decode(data, decode_choices=False, scaling=False, allow_truncated=True)
            phys = m.decode(data, decode_choices=False, scaling=True, allow_truncated=True)
        except Exception as exc:  # cantools raises DecodeError and others on odd payloads
            out.error = str(exc).strip().splitlines()[0] if str(exc).strip() else "undecodable"
            return out
        slots = self.codec.message_slots(mi) if mi >= 0 else None
        for k, sig in enumerate(m.signals):
            if sig.name not in phys:
                continue
            if slots is not None:
                row = self.codec.layout.sig_i[slots[k]]
                if row[S_KIND] == KIND_CRC:
                    continue
                if row[S_HAS_INVALID] and int(raw[sig.name]) == int(row[S_INVALID]):
                    out.signals.append((sig.name, None, sig.unit or ""))
                    continue
            out.signals.append((sig.name, float(phys[sig.name]), sig.unit or ""))
        return out
