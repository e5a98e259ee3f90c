"""One run as a table: the measured inputs and the plant's truth, one row per 10 ms ECU cycle.

Both sources give the same table: a simulated scenario (``tools.identify.simulate``) and a
candump log of our bus with truth frames (``tools.identify.logsource``). Row k holds what the
ECU would decode at cycle k (the input frames of the cycle, held while none arrives) and the
truth of the same instant (the plant samples its sensors and its truth together, phase 0).

Columns of ``meas`` (``MEASURED``; SI, ISO 8855; NaN where sent invalid or not yet received):
    0..3  ws_FL .. ws_RR   [rad/s]  ABS wheel speeds
    4     ax               [m/s^2]  accelerometer (specific force: with gravity, offsets)
    5     ay               [m/s^2]
    6     yaw_rate         [rad/s]  gyro
    7     swa              [rad]    steering-wheel angle
``truth`` has the layout of ``plant.truth`` (``N_TRUTH`` slots); the slots ``NEEDED`` are what
the fits read (a log lacks the positions and the steering-wheel angle: NaN).

``CycleDecoder`` turns frames into rows for both sources: the contract's own codec
(``ecu.com.codec``: E2E checked, invalid raws to NaN) over the input and truth DBCs, the
signal-to-slot maps of the plant's broadcaster read backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import can
import numpy as np

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.plant import truth as T
from vecu.plant.broadcaster import INPUT_SIGNALS, TRUTH_SIGNALS, TRUTH_YAW
from vecu.plant.sensors import slots as PS

MEASURED = ("ws_FL", "ws_FR", "ws_RL", "ws_RR", "ax", "ay", "yaw_rate", "swa")
M_WS, M_AX, M_AY, M_YAW_RATE, M_SWA = 0, 4, 5, 6, 7
N_MEAS = len(MEASURED)
# plant measurement slot -> column of ``meas``
_MEAS_OF_PLANT = {PS.WS + k: M_WS + k for k in range(4)} | {
    PS.AX: M_AX,
    PS.AY: M_AY,
    PS.YAW_RATE: M_YAW_RATE,
    PS.SWA: M_SWA,
}


def _wheels(first: int) -> list[int]:
    return [first + k for k in range(4)]


NEEDED: tuple[int, ...] = (
    T.VX,
    T.VY,
    T.YAW_RATE,
    T.AX,
    T.AY,
    T.ROLL,
    T.PITCH,
    *_wheels(T.OMEGA),
    *_wheels(T.DELTA),
    *_wheels(T.FX),
    *_wheels(T.FY),
    *_wheels(T.FZ),
    *_wheels(T.TORQUE),
)
CYCLE_S = 0.01  # [s]


@dataclass
class RunTable:
    """One run (module docstring). ``name``: the scenario or the log's stem."""

    name: str
    t: np.ndarray  # [s] (n,) cycle times
    meas: np.ndarray  # (n, N_MEAS)
    truth: np.ndarray  # (n, T.N_TRUTH)
    source: str = ""

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """[s] covered by the rows."""
        return len(self) * CYCLE_S

    def complete(self) -> np.ndarray:
        """Rows where every ``NEEDED`` truth slot is finite (bool, (n,))."""
        return np.all(np.isfinite(self.truth[:, list(NEEDED)]), axis=1)

    def trimmed(self) -> RunTable:
        """The rows from the first to the last complete one (a log's head before the first
        truth frames, its tail after the last)."""
        ok = np.flatnonzero(self.complete())
        if ok.size == 0:
            return RunTable(self.name, self.t[:0], self.meas[:0], self.truth[:0], self.source)
        s = slice(int(ok[0]), int(ok[-1]) + 1)
        return RunTable(self.name, self.t[s], self.meas[s], self.truth[s], self.source)

    def cut(self, duration: float | None) -> RunTable:
        """The first ``duration`` seconds (all of it for None)."""
        if duration is None:
            return self
        n = min(len(self), max(round(duration / CYCLE_S), 0) + 1)
        return RunTable(self.name, self.t[:n], self.meas[:n], self.truth[:n], self.source)


def held(x: np.ndarray) -> np.ndarray:
    """``x`` with every non-finite value replaced by the last finite one before it (the
    first finite value before that); all zeros if none is finite. For filter inputs."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    if ok.all():
        return x.copy()
    if not ok.any():
        return np.zeros_like(x)
    idx = np.where(ok, np.arange(x.size), 0)
    np.maximum.accumulate(idx, out=idx)
    out = x[idx]
    out[: int(np.argmax(ok))] = x[int(np.argmax(ok))]
    return out


class CycleDecoder:
    """Frames in, one table row per cycle out (values held between frames)."""

    def __init__(self) -> None:
        self.codec = Codec.from_dbc([dbc.path(dbc.INPUTS), dbc.path(dbc.TRUTH)])
        self.codec.values[:] = np.nan
        self._meas_src = np.array(
            [self.codec.signal_slot(m, s) for m, s, slot in INPUT_SIGNALS if slot in _MEAS_OF_PLANT]
        )
        self._meas_dst = np.array(
            [_MEAS_OF_PLANT[slot] for _m, _s, slot in INPUT_SIGNALS if slot in _MEAS_OF_PLANT]
        )
        self._truth_src = np.array([self.codec.signal_slot(m, s) for m, s, _ in TRUTH_SIGNALS])
        self._truth_dst = np.array([slot for _m, _s, slot in TRUTH_SIGNALS])
        self._yaw = self.codec.signal_slot(TRUTH_YAW[0], TRUTH_YAW[1])
        self._turns = self.codec.signal_slot(TRUTH_YAW[0], TRUTH_YAW[2])
        self._truth_ids = {
            int(self.codec.frame_id[self.codec.message_index(m)]) for m, _s, _ in TRUTH_SIGNALS
        }
        self._input_ids = {
            int(self.codec.frame_id[self.codec.message_index(m)]) for m, _s, _ in INPUT_SIGNALS
        }
        self.seen: set[int] = set()  # IDs of the frames taken (E2E OK or not)

    def take(self, msg: can.Message) -> None:
        """Decode one frame of ours (others are ignored; a frame failing E2E changes nothing)."""
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            return
        mi = self.codec.index_of_id(msg.arbitration_id)
        if mi < 0:
            return
        self.codec.decode(mi, np.frombuffer(bytes(msg.data), dtype=np.uint8))
        self.seen.add(int(msg.arbitration_id))

    def row(self) -> tuple[np.ndarray, np.ndarray]:
        """(measured row (N_MEAS), truth row (N_TRUTH)) of the values held now."""
        meas = np.full(N_MEAS, np.nan)
        meas[self._meas_dst] = self.codec.values[self._meas_src]
        truth = np.full(T.N_TRUTH, np.nan)
        truth[self._truth_dst] = self.codec.values[self._truth_src]
        yaw, turns = self.codec.values[self._yaw], self.codec.values[self._turns]
        truth[T.YAW] = yaw + 2.0 * math.pi * turns
        return meas, truth

    def missing_truth(self) -> list[str]:
        """Names of the truth messages no frame was seen of."""
        names = []
        for fid in sorted(self._truth_ids - self.seen):
            names.append(self.codec.message_names[self.codec.index_of_id(fid)])
        return names

    @property
    def saw_inputs(self) -> bool:
        return bool(self._input_ids & self.seen)
