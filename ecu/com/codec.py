"""The codec: built once from DBC files, then encodes and decodes without allocating.

    codec = Codec.from_dbc([dbc.path("vecu_inputs.dbc")])
    mi = codec.message_index("WHEEL_SPEED_FRONT")
    codec.values[codec.signal_slot("WHEEL_SPEED_FRONT", "WS_FL")] = 12.34
    data = codec.encode(mi)           # preallocated bytearray, E2E header filled
    verdict = codec.decode(mi, data)  # values written only if the frame is taken

``values`` holds one physical value (SI, the DBC's unit) per signal; NaN means
"invalid" both ways. ``saturations`` counts saturated encodes per signal and ``rx``
holds the per-message E2E receiver state (``ecu.com.e2e`` RX_* slots). The
numerical work is in ``ecu.com.kernels``; this class only owns the buffers.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import cantools
import numpy as np

from vecu.common import dbcnames
from vecu.common.dbcfiles import load_dbc
from vecu.common.errors import ConfigError
from vecu.ecu.com import e2e, kernels
from vecu.ecu.com.crc import CRC8_TABLE
from vecu.ecu.com.layout import M_CYCLE_NS, M_DATA_ID, M_ID, M_LENGTH, Layout, build_layout


def load_database(paths: Iterable[str | Path]) -> cantools.database.can.Database:
    """Parse DBC files into one cantools database; a broken file is a ``ConfigError``.

    Parsed once per process while the files are unchanged (``common.dbcfiles``); each call
    gets a database of its own."""
    return load_dbc(list(paths))


class Codec:
    """Fast, allocation-free codec for the messages of one or more DBC files."""

    def __init__(
        self,
        db: cantools.database.can.Database,
        *,
        require_cycle_time: bool = True,
        required: Mapping[str, Sequence[str]] | None = None,
    ) -> None:
        if required:
            check_required(db, required)
        self.db = db
        self.layout: Layout = build_layout(db, require_cycle_time=require_cycle_time)
        lay = self.layout
        self.message_names = lay.message_names
        self.frame_id = lay.msg_i[:, M_ID].copy()
        self.length = lay.msg_i[:, M_LENGTH].copy()
        self.cycle_ns = lay.msg_i[:, M_CYCLE_NS].copy()
        self.data_id = lay.msg_i[:, M_DATA_ID].copy()
        self.values = np.zeros(len(lay.signal_names), dtype=np.float64)
        self.saturations = np.zeros(len(lay.signal_names), dtype=np.int64)
        self.rx = e2e.new_rx_state(len(lay.message_names))
        self.tx_counter = np.zeros(len(lay.message_names), dtype=np.int64)
        # One bytearray per message; the numpy views share its memory, so the kernels
        # write straight into what python-can sends.
        self.tx_bytes = [bytearray(int(n)) for n in self.length]
        self._tx_views = [np.frombuffer(b, dtype=np.uint8) for b in self.tx_bytes]
        self._index = {name: i for i, name in enumerate(lay.message_names)}
        self._slots = {ms: k for k, ms in enumerate(lay.signal_names)}

    @classmethod
    def from_dbc(cls, paths: str | Path | Iterable[str | Path], **kwargs) -> Codec:
        if isinstance(paths, (str, Path)):
            paths = [paths]
        return cls(load_database(paths), **kwargs)

    # --- names -> indices (start-up only) -------------------------------------------
    def message_index(self, name: str) -> int:
        return dbcnames.message_index(self._index, self.message_names, name)

    def signal_slot(self, message: str, signal: str) -> int:
        self.message_index(message)
        return dbcnames.signal_slot(self._slots, self.layout.signal_names, message, signal)

    def message_slots(self, mi: int) -> range:
        first = int(self.layout.msg_i[mi, 2])
        return range(first, first + int(self.layout.msg_i[mi, 3]))

    def index_of_id(self, frame_id: int) -> int:
        """Message index of an 11-bit ID, -1 if the DBC has no such message."""
        if 0 <= frame_id < self.layout.id_to_msg.size:
            return int(self.layout.id_to_msg[frame_id])
        return -1

    # --- hot path -------------------------------------------------------------------
    def encode(self, mi: int) -> bytearray:
        """Encode message ``mi`` from ``values``; returns its preallocated bytearray.

        The E2E counter advances 0..14 per call. The buffer is overwritten by the next
        ``encode`` of the same message.
        """
        lay = self.layout
        kernels.encode_frame(
            mi,
            self.values,
            self._tx_views[mi],
            self.tx_counter,
            lay.msg_i,
            lay.sig_i,
            lay.sig_f,
            self.saturations,
            CRC8_TABLE,
        )
        return self.tx_bytes[mi]

    def decode(self, mi: int, data: bytes | bytearray | np.ndarray, t_ns: int = 0) -> int:
        """Receive one frame of message ``mi``; returns the verdict (``kernels.RESULT_NAMES``)."""
        lay = self.layout
        return kernels.decode_frame(
            mi,
            data,
            0,
            len(data),
            t_ns,
            lay.msg_i,
            lay.sig_i,
            lay.sig_f,
            self.values,
            self.rx,
            CRC8_TABLE,
        )

    def decode_staged(self, stage) -> int:
        """Receive every frame staged in ``stage`` (an ``RxStage``) in one kernel call.

        ``stage.results`` gets each frame's verdict; returns the number of frames taken.
        """
        lay = self.layout
        return kernels.decode_batch(stage.n, stage.ids, stage.lengths, stage.data, stage.t_ns,
                                    lay.id_to_msg, lay.msg_i, lay.sig_i, lay.sig_f, self.values,
                                    self.rx, CRC8_TABLE, stage.results)  # fmt: skip

    # --- slow helpers for tools and tests -----------------------------------------------
    def message_values(self, mi: int) -> dict[str, float]:
        """The current values of message ``mi`` as {signal: value} (allocates)."""
        return {
            self.layout.signal_names[k][1]: float(self.values[k]) for k in self.message_slots(mi)
        }

    def set_values(self, mi: int, values: Mapping[str, float]) -> None:
        for sig, v in values.items():
            self.values[self.signal_slot(self.message_names[mi], sig)] = v


def check_required(db, required: Mapping[str, Sequence[str]]) -> None:
    """Raise ``ConfigError`` if the database lacks a required message or signal."""
    names = {m.name: m for m in db.messages}
    for msg, sigs in required.items():
        if msg not in names:
            raise ConfigError(
                f"the DBC lacks the required message {msg}; use the shipped DBC or add the message"
            )
        have = {s.name for s in names[msg].signals}
        for s in sigs:
            if s not in have:
                raise ConfigError(f"the DBC's message {msg} lacks the required signal {s}")
