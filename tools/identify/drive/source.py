"""A drive's sensor log as a table, one row per 10 ms cycle, with no truth in it.

Two sources, one ``DriveTable``:

- our own bus (a ``vecu run`` traffic.log, any format python-can reads): only the frames of
  ``dbc/vecu_inputs.dbc`` are decoded (``input_ids``), by the contract's codec through
  ``tools.identify.table.CycleDecoder`` (E2E checked, invalid raws NaN), grouped into the
  ECU's cycles by ``tools.replay.cycles``. The plant's truth frames (``TRUTH_*``) are dropped
  before decoding: the result cannot depend on them (a test changes them and compares);
- another car's log through its DBC and a mapping: ``tools.replay.series.input_series``,
  the machinery of ``vecu replay --dbc --mapping`` (units, signs, wheel speeds in m/s over
  the parameter file's radius), plus the sheet's ``speed_reference`` if mapped.

Columns (SI, ISO 8855, NaN where invalid or not yet received): ``w`` (n, 4) ABS wheel speeds
FL FR RL RR [rad/s], ``ax``, ``ay`` accelerometer [m/s^2] (specific force: gravity of roll
and pitch included when the IMU reads it), ``r`` gyro [rad/s], ``swa`` steering-wheel angle
[rad], ``ref`` a speed reference [m/s] or None, ``t`` [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tools.errors import UserError

CYCLE_S = 0.01  # [s]


@dataclass
class DriveTable:
    """One drive (module docstring)."""

    name: str
    t: np.ndarray  # [s] (n,)
    w: np.ndarray  # [rad/s] (n, 4)
    ax: np.ndarray  # [m/s^2]
    ay: np.ndarray  # [m/s^2]
    r: np.ndarray  # [rad/s]
    swa: np.ndarray  # [rad]
    ref: np.ndarray | None = None  # [m/s]
    source: str = ""

    def __len__(self) -> int:
        return int(self.t.size)

    def complete(self) -> np.ndarray:
        """(n,) rows where every input is finite."""
        cols = np.column_stack([self.w, self.ax, self.ay, self.r, self.swa])
        return np.all(np.isfinite(cols), axis=1)

    def cut(self, duration: float | None) -> DriveTable:
        """The first ``duration`` seconds (all for None)."""
        if duration is None:
            return self
        n = min(len(self), round(duration / CYCLE_S) + 1)
        ref = None if self.ref is None else self.ref[:n]
        return DriveTable(
            self.name,
            self.t[:n],
            self.w[:n],
            self.ax[:n],
            self.ay[:n],
            self.r[:n],
            self.swa[:n],
            ref,
            self.source,
        )


def input_ids() -> set[int]:
    """Frame IDs of our input contract (``dbc/vecu_inputs.dbc``): all a drive may use."""
    import dbc
    from ecu.com.codec import Codec

    codec = Codec.from_dbc([dbc.path(dbc.INPUTS)])
    return {int(i) for i in codec.frame_id}


def read_own_log(path: str | Path) -> DriveTable:
    """A drive from a log of our bus; truth frames are dropped unread (module docstring)."""
    from tools.identify.table import M_AX, M_AY, M_SWA, M_WS, M_YAW_RATE, CycleDecoder
    from tools.inspect.logio import read_log

    path = Path(path)
    keep = input_ids()
    frames = (  # streamed: the log is never held whole
        m
        for m in read_log(path)
        if not m.is_extended_id and not m.is_error_frame and m.arbitration_id in keep
    )
    dec = CycleDecoder()
    rows, t = [], []
    for _k, t_ns, group in _cycles(frames, path):
        for msg in group:
            dec.take(msg)
        rows.append(dec.row()[0])
        t.append(t_ns * 1e-9)
    if not rows:
        raise UserError(
            f"the log {path} has no input frames of vecu_inputs.dbc; not our bus "
            "(give --dbc and --mapping for another car's log)"
        )
    m = np.array(rows)
    return DriveTable(
        name=path.stem if path.stem != "traffic" else path.parent.name,
        t=np.array(t),
        w=m[:, M_WS : M_WS + 4],
        ax=m[:, M_AX],
        ay=m[:, M_AY],
        r=m[:, M_YAW_RATE],
        swa=m[:, M_SWA],
        source=f"log of our bus: {path} (input frames only)",
    )


def _cycles(frames, path: Path):
    """The frames in the ECU's 10 ms cycles of log time (``tools.replay.cycles``)."""
    from tools.replay.cycles import continuous_cycles

    return continuous_cycles(frames, f"the log {path}", "a drive must be continuous")


def read_foreign_log(path: str | Path, foreign, reference: str | None) -> DriveTable:
    """A drive from another car's log through ``foreign`` (``tools.replay.setup.Foreign``:
    its DBC and mapping); ``reference`` names a speed reference of the mapping or None."""
    import dbc as ours
    from ecu.com.codec import Codec
    from ecu.runtime.iomap import REQUIRED_INPUTS
    from tools.inspect.logio import read_log
    from tools.replay.series import input_series

    path = Path(path)
    m = foreign.mapping
    if reference is not None and reference not in m.reference:
        have = ", ".join(m.reference) or "none"
        raise UserError(
            f"the sheet's speed_reference {reference!r} is not a [reference] of "
            f"the mapping {m.path.name} (it has: {have})"
        )
    inputs = Codec.from_dbc(ours.path(ours.INPUTS), required=REQUIRED_INPUTS)
    s = input_series(read_log(path), m, foreign.db, inputs)
    if s.frames_read == 0:
        raise UserError(f"the log {path} holds no CAN frames")
    v = s.values
    ref = None
    if reference is not None:
        if m.reference[reference].si_unit != "m/s":
            raise UserError(
                f"the speed reference {reference!r} is not a speed in a unit "
                "the mapping converts to m/s; give its unit in the mapping"
            )
        ref = np.abs(v[reference])
    t = s.t.copy()
    return DriveTable(
        name=path.stem,
        t=t,
        w=np.abs(np.column_stack([v[k] for k in ("ws_fl", "ws_fr", "ws_rl", "ws_rr")])),
        ax=v["ax"],
        ay=v["ay"],
        r=v["yaw_rate"],
        swa=v["swa"],
        ref=ref,
        source=f"log of another car: {path} through {m.path.name}",
    )
