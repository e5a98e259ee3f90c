"""A drive's sensor log as a table, one row per 10 ms cycle, with no truth in it.

Two sources, one ``DriveTable``:

- our own bus (a ``vecu run`` traffic.log, any format python-can reads): only the frames of
  ``dbc/vecu_inputs.dbc`` are decoded (``input_ids``), by the contract's codec through
  ``tools.identify.table.CycleDecoder`` (E2E checked, invalid raws NaN), grouped into the
  ECU's cycles by ``tools.replay.cycles``. The plant's truth frames (``TRUTH_*``) are never
  decoded: the result cannot depend on their payloads (a test changes them and compares);
- another car's log through its DBC and a mapping: ``tools.mapping.series.input_series``,
  the machinery of ``vecu replay --dbc --mapping`` (units, signs, wheel speeds in m/s over
  the parameter file's radius), plus the sheet's ``speed_reference`` if mapped.

Columns (SI, ISO 8855, NaN where invalid or not yet received): ``w`` (n, 4) ABS wheel speeds
FL FR RL RR [rad/s], ``ax``, ``ay`` accelerometer [m/s^2] (specific force: gravity of roll
and pitch included when the IMU reads it), ``r`` gyro [rad/s], ``swa`` steering-wheel angle
[rad], ``ref`` a speed reference [m/s] or None, ``t`` [s].

Memory is bounded by design, as for ``identify --log`` (``tools.identify.logsource``): at
most ``MAX_LOG_S`` (10 min) of a drive, or ``--duration`` when shorter, is read; the
reading stops there with a warning naming where (the fits hold every row they use). Our
bus's log must be one continuous recording (``tools.replay.cycles``): a gap, time going
back, a timestamp that is not a time (any frame's: the timestamps of the truth frames are
checked with the others', their payloads never read) or standing still is one sentence
naming the frame. Another car's log is split into segments as ``vecu replay`` splits it
(``tools.replay.timeline``; one NaN row between them), its 10 minutes are of recording (a
gap costs nothing: ``Bounded``), and a log of more than ``MAX_SEGMENTS`` segments or none
with a time is one sentence.
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vecu.tools.cli.errors import UserError

CYCLE_S = 0.01  # [s]
MAX_SEGMENTS = 1000  # a drive log split into more is refused (a break every 0.6 s of 10 min)
log = logging.getLogger(__name__)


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
    from vecu import dbc
    from vecu.ecu.com.codec import Codec

    codec = Codec.from_dbc([dbc.path(dbc.INPUTS)])
    return {int(i) for i in codec.frame_id}


def read_own_log(path: str | Path, duration: float | None = None) -> DriveTable:
    """The first ``duration`` seconds (at most ``MAX_LOG_S``) of a drive from a log of our
    bus; truth frames are not decoded (module docstring)."""
    from vecu.tools.identify.table import M_AX, M_AY, M_SWA, M_WS, M_YAW_RATE, N_MEAS, CycleDecoder
    from vecu.tools.inspect.logio import read_log
    from vecu.tools.replay.cycles import RowBlocks, continuous_cycles

    path = Path(path)
    limit_s = _limit(duration)
    last = round(limit_s / CYCLE_S)  # the last cycle read (as DriveTable.cut keeps)
    keep = input_ids()
    frames = read_log(path)  # streamed: the log is never held whole
    dec = CycleDecoder()
    rows = RowBlocks(1 + N_MEAS)
    cycles = continuous_cycles(frames, f"the log {path}", "a drive must be continuous")
    cut_at = None  # said once the log is found usable: a log refused says one sentence only
    for k, t_ns, group in cycles:
        if k > last:
            cut_at = f"cycles 0 to {last}"
            break
        for msg in group:
            if not msg.is_extended_id and not msg.is_error_frame and msg.arbitration_id in keep:
                dec.take(msg)
        rows.append(t_ns * 1e-9, dec.row()[0])
    cycles.close()
    frames.close()
    if not dec.saw_inputs:
        raise UserError(
            f"the log {path} has no input frames of vecu_inputs.dbc; not our bus "
            "(give --dbc and --mapping for another car's log)"
        )
    if cut_at is not None:
        _said_cut(path, duration, cut_at)
    _said_truncated(path, frames)
    a = rows.array()
    m = a[:, 1:]
    return DriveTable(
        name=path.stem if path.stem != "traffic" else path.parent.name,
        t=np.ascontiguousarray(a[:, 0]),
        w=m[:, M_WS : M_WS + 4],
        ax=m[:, M_AX],
        ay=m[:, M_AY],
        r=m[:, M_YAW_RATE],
        swa=m[:, M_SWA],
        source=f"log of our bus: {path} (input frames only)",
    )


def read_foreign_log(
    path: str | Path, foreign, reference: str | None, duration: float | None = None
) -> DriveTable:
    """The first ``duration`` seconds of recording (at most ``MAX_LOG_S``) of a drive from
    another car's log through ``foreign`` (``tools.mapping.setup.Foreign``: its DBC and
    mapping); ``reference`` names a speed reference of the mapping or None."""
    from vecu import dbc as ours
    from vecu.ecu.com.codec import Codec
    from vecu.ecu.runtime.iomap import REQUIRED_INPUTS
    from vecu.tools.inspect.logio import read_log
    from vecu.tools.mapping.series import input_series

    path = Path(path)
    m = foreign.mapping
    if reference is not None and reference not in m.reference:
        have = ", ".join(m.reference) or "none"
        raise UserError(
            f"the sheet's speed_reference {reference!r} is not a [reference] of "
            f"the mapping {m.path.name} (it has: {have})"
        )
    inputs = Codec.from_dbc(ours.path(ours.INPUTS), required=REQUIRED_INPUTS)
    frames = read_log(path)
    bounded = Bounded(frames, _limit(duration), f"the log {path}")
    s = input_series(bounded, m, foreign.db, inputs)
    frames.close()
    if s.frames_read == 0:
        raise UserError(f"the log {path} holds no CAN frames")
    if bounded.timeline.nonfinite == bounded.timeline.frames_read:
        raise UserError(
            f"no frame of the log {path} has a timestamp that is a time (NaN or inf); "
            "record it with timestamps"
        )
    v = s.values
    ref = None
    if reference is not None:
        if m.reference[reference].si_unit != "m/s":
            raise UserError(
                f"the speed reference {reference!r} is not a speed in a unit "
                "the mapping converts to m/s; give its unit in the mapping"
            )
        ref = np.abs(v[reference])
    if bounded.cut:  # (said once the log is found usable: a refusal is one sentence)
        _said_cut(path, duration, bounded.cut)
    _said_truncated(path, frames)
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


def _limit(duration: float | None) -> float:
    """[s] of a drive read: ``duration``, at most ``MAX_LOG_S`` (as ``identify --log``)."""
    from vecu.tools.identify.logsource import MAX_LOG_S

    return MAX_LOG_S if duration is None else min(float(duration), MAX_LOG_S)


def _said_cut(path: Path, duration: float | None, where: str) -> None:
    """The warning that a drive log is read only up to ``where`` (unless ``--duration``
    asked for less)."""
    from vecu.tools.identify.logsource import MAX_LOG_S

    if duration is None or duration > MAX_LOG_S:
        log.warning("the log %s is longer than %g s: the drive calibration reads its first %g s "
                    "(%s) and leaves the rest; cut it or give --duration", path, MAX_LOG_S,
                    MAX_LOG_S, where)  # fmt: skip


def _said_truncated(path: Path, frames) -> None:
    cut = frames.truncated()
    if cut:
        log.warning("the log %s is truncated (%s): read up to its cut", path, cut)


class Bounded:
    """The frames of a log in file order (each as read, NaN timestamps and all), up to
    ``limit_s`` of recording: the segments' durations as ``Timeline`` splits the log (a
    gap costs nothing), so a reader of the frames that splits them the same way never
    takes more than ``limit_s`` of cycles, whatever the timestamps. The iteration stops
    at the first frame beyond (``cut`` says where); a log of more than ``MAX_SEGMENTS``
    segments is a ``UserError`` (not a drive: a break every few cycles)."""

    def __init__(self, frames: Iterable, limit_s: float, label: str) -> None:
        from vecu.tools.replay.timeline import Timeline

        self.frames, self.limit_s, self.label = frames, limit_s, label
        self.timeline = Timeline(label=label)
        self.cut: str | None = None

    def __iter__(self) -> Iterator:
        tl, raw, index = self.timeline, deque(), {}  # frames read, not yet passed on
        read = 0

        def tee() -> Iterator:
            nonlocal read
            for msg in self.frames:
                raw.append(msg)
                index[id(msg)] = read
                read += 1
                yield msg

        done_s, cur, out = 0.0, 0, 0  # [s] of the segments before ``cur``; frames passed on
        for seg, t_ns, msg in tl.frames(tee()):
            if seg != cur:
                prev = tl.segments[cur]
                done_s, cur = done_s + prev.t_last - prev.t0, seg
                if seg >= MAX_SEGMENTS:
                    raise UserError(
                        f"{self.label} breaks into more than {MAX_SEGMENTS} segments (gaps, "
                        "time going back, timestamps that are not times) by frame "
                        f"{tl.frames_read}: it is not one drive; give the continuous parts"
                    )
            if done_s + t_ns * 1e-9 > self.limit_s:
                self.cut = f"its first {out} frames, to t = {msg.timestamp:.6f} s"
                return
            upto = index.pop(id(msg), -1)  # pass on the file's frames up to this one (-1: done)
            while out <= upto:
                index.pop(id(raw[0]), None)
                out += 1
                yield raw.popleft()
        yield from raw
