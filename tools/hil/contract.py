"""The ECU's frames as the test bench reads them: cantools decodes, the plant's CRC checks.

The bench judges an ECU under test by the contract, not by our ECU's code: nothing here (or
in ``rig`` and ``checks``) uses ``ecu.com``. Per message of the outputs DBC:
    a frame is readable when its length is the DBC's, its E2E header holds (the CRC of
    ``plant.contract.e2e`` with the DBC's Data ID, counter 0..14) and every raw value lies in
    its DBC [min|max] range or is the signal's InvalidRaw;
    its values are cantools' raw decode scaled with the DBC's factor and offset (SI units),
    NaN for a signal that carries its InvalidRaw.
"""

from __future__ import annotations

import numpy as np

from vecu.common.errors import ConfigError
from vecu.plant.contract import e2e
from vecu.plant.contract.dbcfile import attribute, load
from vecu.plant.contract.encoder import e2e_header, raw_range


class OutputContract:
    """What the bench needs of the ECU's DBC: IDs, cycle times, Data IDs, a decoder."""

    def __init__(self, db) -> None:
        self.db = db
        msgs = list(db.messages)
        self.message_names: tuple[str, ...] = tuple(m.name for m in msgs)
        self.frame_id = np.array([m.frame_id for m in msgs], dtype=np.int64)
        self.cycle_ns = np.array([int(m.cycle_time or 0) * 1_000_000 for m in msgs])  # [ns]
        self.length = [m.length for m in msgs]
        self.data_id: list[int | None] = []
        self.signals: list[tuple[str, ...]] = []
        self._msgs = msgs
        self._tables = []
        for m in msgs:
            where = f"message {m.name} (0x{m.frame_id:X})"
            hdr = e2e_header(m, where)
            self.data_id.append(None if hdr is None else hdr.data_id)
            self.signals.append(tuple(s.name for s in m.signals))
            rows = []
            for s in m.signals:
                lo, hi = raw_range(s, f"signal {s.name} of {where}")
                inv = attribute(s, "InvalidRaw")
                rows.append((s.name, float(s.scale), float(s.offset), lo, hi, inv))
            self._tables.append(rows)
        self._index = {name: i for i, name in enumerate(self.message_names)}

    @classmethod
    def from_dbc(cls, paths) -> OutputContract:
        return cls(load(paths))

    def message_index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise ConfigError(f"message {name!r} is not in the ECU's DBC") from None

    def decode(self, mi: int, data: bytes) -> np.ndarray | None:
        """Physical values of every signal of message ``mi`` (DBC order; NaN: invalid), or
        None if the frame is not readable (see the module docstring)."""
        if len(data) != self.length[mi]:
            return None
        data_id = self.data_id[mi]
        if data_id is not None and not e2e.crc_holds(data_id, data):
            return None
        raw = self._msgs[mi].decode(bytes(data), scaling=False, decode_choices=False)
        out = np.empty(len(self._tables[mi]))
        for k, (name, scale, offset, lo, hi, inv) in enumerate(self._tables[mi]):
            r = raw[name]
            if inv is not None and r == inv:
                out[k] = np.nan
            elif not lo <= r <= hi:
                return None
            else:
                out[k] = r * scale + offset
        return out
