"""Scoring a replay of our own log against the plant's truth frames it carries.

A log written by ``vecu run`` (or ``vecu plant``) holds the TRUTH_* frames of
``vecu_truth.dbc`` beside the inputs; the ECU never reads them. ``TruthScore`` is handed to
the ``Replayer``: ``cycle(frames)`` after each cycle of an own log decodes the cycle's truth
frames and keeps the held truth of that cycle; ``estimates(segment, valid, est)`` keeps the
block of estimates the replay produced; ``metrics()`` scores them the one way
(``tools.report.score``, as ``vecu run`` and ``vecu report`` do): the estimate of cycle k
against the truth of cycle k + ``ALIGN_CYCLES`` (its instant), on the cycles whose dependent
estimates were sent valid and whose truth is complete, the yaw angle from the first of
them. A pair of cycles across a segment boundary (the ECU was re-initialised) is not scored.

The truth is the log's, quantised by the truth DBC, so the figures agree with the run that
wrote the log to the truth's resolution, not bit for bit. Memory: the rows not scored yet
(a block of the replay's estimates, ``Replayer.block_cycles``), whatever the log's length:
each block is scored when it comes (``tools.report.score.Scorer``: sums and extremes).
"""

from __future__ import annotations

import math

import numpy as np

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.tools.rig.run_recorder import ALIGN_CYCLES, ESTIMATES, SCORED_TRUTH

# truth key -> (truth message, signal): the truth DBC mirrors the estimates' (EST_* -> TRUTH_*)
TRUTH_SIGNALS = {
    k: ("TRUTH_" + msg.removeprefix("EST_"), sig) for k, (msg, sig) in ESTIMATES.items()
}
YAW = (("TRUTH_VEHICLE_ANGLES", "YAW_ANGLE"), ("TRUTH_VEHICLE_ANGLES", "YAW_TURNS"))


class TruthScore:
    """Held truth and replayed estimates, scored as they come; ``metrics()`` at the end."""

    def __init__(self, est_keys: tuple[str, ...]) -> None:
        from vecu.tools.report.score import Scorer

        self.codec = Codec.from_dbc([dbc.path(dbc.TRUTH)], require_cycle_time=False)
        c = self.codec
        c.values[:] = np.nan
        self.keys = [k for k in SCORED_TRUTH if k != "yaw"]
        self._slots = np.array([c.signal_slot(*TRUTH_SIGNALS[k]) for k in self.keys])
        self._yaw = (c.signal_slot(*YAW[0]), c.signal_slot(*YAW[1]))
        self._est_cols = [est_keys.index(k) for k in SCORED_TRUTH]
        # rows not scored yet: the truth of each cycle, the estimates in blocks
        self._truth: list[np.ndarray] = []
        self._est: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._scorer = Scorer()
        self.frames = 0  # truth frames seen

    def cycle(self, frames) -> None:
        """After an own log's cycle: decode its truth frames, keep the cycle's held truth."""
        c = self.codec
        for msg in frames:
            if msg.is_extended_id:
                continue
            mi = c.index_of_id(msg.arbitration_id)
            if mi >= 0:  # held values change only when the frame passes E2E
                c.decode(mi, np.frombuffer(bytes(msg.data), np.uint8))
                self.frames += 1
        v = c.values
        yaw = v[self._yaw[0]] + 2.0 * math.pi * v[self._yaw[1]]
        self._truth.append(np.append(v[self._slots], yaw))

    def slots(self) -> np.ndarray:
        """The codec slots of a cycle's truth row for ``rows``: the scored keys', then the
        yaw angle's two (``YAW``)."""
        return np.array([*self._slots, *self._yaw], np.intp)

    def rows(self, held: np.ndarray, frames: int) -> None:
        """``cycle`` for a block of cycles decoded elsewhere (``tools.replay.feed``): their
        held values at ``slots()`` [cycles, slots] and the truth frames decoded."""
        n = len(self._slots)
        yaw = held[:, n] + 2.0 * math.pi * held[:, n + 1]
        self._truth.extend(np.column_stack([held[:, :n], yaw]))
        self.frames += frames

    def estimates(self, segment: np.ndarray, valid: np.ndarray, est: np.ndarray) -> None:
        """A block of the replay's rows: segment, valid, estimates (columns ``est_keys``);
        the rows whose truth has come are scored and dropped (memory: about a block)."""
        self._est.append((segment.copy(), valid.copy(), est[:, self._est_cols].copy()))
        self._score_ready()

    def _score_ready(self) -> None:
        """Score every row i whose pair (truth and segment of row i + a) is here; keep the
        last ``ALIGN_CYCLES`` rows of each side for the next pairs."""
        if not self._est or not self._truth:
            return
        seg, valid, est = (np.concatenate(x) for x in zip(*self._est, strict=True))
        truth = np.array(self._truth)
        n, a = min(len(truth), len(seg)), ALIGN_CYCLES
        m = n - a
        if m <= 0:
            self._est = [(seg, valid, est)]
            return
        same = seg[:m] == seg[a : a + m]
        t_rows = truth[a : a + m]
        complete = np.isfinite(t_rows).all(axis=1)
        ok = ((valid[:m] == 1) & same & complete).astype(np.int8)
        names = [*self.keys, "yaw"]
        t = {k: t_rows[:, i] for i, k in enumerate(names)}
        e = {k: est[:m, i] for i, k in enumerate(SCORED_TRUTH)}
        self._scorer.add(t, e, ok)
        self._est = [(seg[m:], valid[m:], est[m:])]
        self._truth = [r.copy() for r in truth[m:]]  # not views of the whole block

    def metrics(self) -> dict[str, float] | None:
        """The paper metrics of the replay (None: the log has no truth frames)."""
        if not self.frames or (not self._scorer.rows and not self._est):
            return None
        self._score_ready()
        out = self._scorer.result()
        out.pop("valid_fraction", None)  # the replay's own (valid cycles / cycles) stands
        return out or None
