"""The replay's block of output rows: a cycle's outputs kept, a block written at a time.

``OutputRows`` is the part of ``runner.Replayer`` that owns the buffers of ``block_cycles``
rows (per cycle: time and segment, valid, the ECU's output values and TX bytes, the decoded
inputs, the stated 1-sigma, the references) and writes a full block in one pass: estimates
to the sink, the physics consistency, the truth score, the ECU's frames to the writer.
Rows come one cycle at a time (``Replayer._after``) or a run of cycles at once
(``rows_done``, the compiled loop of ``batch``, which fills the buffers itself).
"""

from __future__ import annotations

import math

import can
import numpy as np

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.rig.run_recorder import SIGMAS

P = ECU_CYCLE_NS


class OutputRows:
    """Mixin of ``Replayer``: its attributes (ecu, sink, writer, ...) are the replayer's."""

    def _alloc_block(self) -> None:
        b = 1 if self._realtime else self.block_cycles
        self._meta = np.zeros((b, 4))
        self._vals = np.zeros((b, self.ecu.outputs.values.size))
        self._tx = np.zeros((b, *self.ecu.tx_bytes.shape), dtype=np.uint8)
        self._refs = np.full((b, len(self.ref_names)), np.nan)
        self._in = np.full((b, self._in_slots.size), np.nan)
        self._sig = np.full((b, len(SIGMAS)), np.nan)
        self._fed_log: list[can.Message] = []
        self._n = 0

    def rows_done(self, k0: int, n: int, valid: np.ndarray) -> None:
        """Rows ``_n .. _n + n - 1`` were filled for cycles ``k0 ..`` of the segment (all but
        time, segment and valid, set here as ``Replayer._after`` sets them); flush when full."""
        i = self._n
        k = np.arange(k0, k0 + n)
        meta = self._meta[i : i + n]
        meta[:, 0] = self._t_off + k * P * 1e-9
        meta[:, 1] = self._seg
        meta[:, 2] = valid
        meta[:, 3] = self._seg_t0 + k * P * 1e-9
        self._n = i + n
        self.cycles += n
        if self._n == self._vals.shape[0]:
            self._flush()

    def _flush(self) -> None:
        n = self._n
        if n == 0:
            return
        meta, vals = self._meta[:n], self._vals[:n]
        est = vals[:, self._slots]
        yaw = vals[:, self._yaw[0]] + 2.0 * math.pi * vals[:, self._yaw[1]]
        valid = meta[:, 2].astype(np.int8)
        self.valid_cycles += int(valid.sum())
        est = np.column_stack([est, yaw])
        seg = meta[:, 1].astype(np.int64)
        quality = vals[:, self._q].astype(np.int8)
        self._sink.write(meta[:, 0], seg, valid, est, self._refs[:n], quality, self._sig[:n])
        self.consistency.add(est, quality, self._in[:n], self._refs[:n])
        if self.truth is not None and self.converter is None:
            self.truth.estimates(seg, valid, est)
        self.out += n * len(ecu_ids := self.ecu.outputs.frame_id)
        if self.writer is not None:
            self._write_frames(meta[:, 3], ecu_ids, n)
        self._n = 0

    def _write_frames(self, stamps: np.ndarray, ids, n: int) -> None:
        w, ch = self.writer, self.channel
        if not self._fed_log and hasattr(w, "write_block"):
            w.write_block(stamps, ids, self._tx[:n], self.ecu.tx_length)  # one pass
            return
        fed = iter(self._fed_log)
        pending = next(fed, None)
        ids = [int(f) for f in ids]
        for i in range(n):
            stamp = float(stamps[i])
            while pending is not None and pending.timestamp <= stamp:
                w.on_message_received(pending)
                pending = next(fed, None)
            rows = self._tx[i]
            for j, fid in enumerate(ids):
                w.on_message_received(can.Message(timestamp=stamp, arbitration_id=fid,
                                                  is_extended_id=False, data=rows[j].tobytes(),
                                                  channel=ch))  # fmt: skip
        while pending is not None:
            w.on_message_received(pending)
            pending = next(fed, None)
        self._fed_log.clear()
