"""Where a replay's ECU cycles begin: between the senders' bursts, never inside one.

On a real bus every sender has its own phase: the IMU's and the steering sensor's frames of
an instant come 1-2 ms after the ABS frame of that instant (a foreign car's log), or up to
most of a cycle later. With the cycle boundary at the log's first frame, frames that arrive
after it by even a millisecond wait for the next cycle: the ECU fused wheel speeds of t_k with
an IMU of t_(k-1) (measured: IMU and steering 2 ms after the wheel speeds, sine with dwell,
vehicle 2, ekf: yaw 0.045 -> 0.30 deg, Fy 2.6 -> 3.4 %). A real ECU's schedule is placed
after the bursts it reads; so is the replay's:

    phase_k   each input stream's frames' times modulo the cycle P (10 ms), over the log's
              first ``LOOKAHEAD`` frames, as a circular mean (a stream whose phase wanders,
              resultant length below ``STEADY``, is left out: it has no burst to keep whole)
    boundary  the middle of the largest circular gap between the streams' phases

Cycle k then takes the frames between two boundaries, and every stream's sample of one
instant lands in one cycle whatever the senders' phases (up to bursts as wide as a cycle
less their jitter). A log of ``vecu run`` (every frame of a cycle stamped t_k) keeps its
cycles: one phase, the boundary half a cycle after it. ``phase_of`` is used by
``tools.replay.runner``; ``describe`` is the sentence its summary prints.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.replay.frameblock import EXTENDED, FrameBlock

if TYPE_CHECKING:
    import can

P = ECU_CYCLE_NS  # [ns]
LOOKAHEAD = 4000  # frames of the log's start looked at (all IDs; ~2 s of a busy car bus)
STEADY = 0.8  # [-] resultant length of a stream's phases below which it has no steady phase
MIN_FRAMES = 10  # of a stream, for its phase


@dataclass(frozen=True)
class CyclePhase:
    """The cycle boundary found (``boundary_ns`` modulo P of log time) and what it rests on."""

    boundary_ns: int | None  # None: no stream with a steady phase (the first frame's kept)
    phases_ns: dict[str, int] = field(default_factory=dict)  # stream -> its phase mod P
    unsteady: tuple[str, ...] = ()  # streams left out
    asked: bool = False  # the first frame's boundary because the user asked for it

    def offset_ns(self, segment_t0: float) -> int:
        """[ns] 0 .. P - 1: the first boundary after a segment that starts at ``segment_t0``
        [s] (the replay's cycle k of that segment ends there plus k P)."""
        if self.boundary_ns is None:
            return 0
        return (self.boundary_ns - _ns_mod(segment_t0)) % P

    def doc(self) -> dict:
        return {
            "boundary_ms": None if self.boundary_ns is None else self.boundary_ns / 1e6,
            "stream_phases_ms": {k: v / 1e6 for k, v in self.phases_ns.items()},
            "unsteady": list(self.unsteady),
        }


def _ns_mod(t_s: float) -> int:
    """A log time [s] modulo P in ns, from whole microseconds (candump's resolution)."""
    return (round(t_s * 1e6) * 1000) % P


def phase_of(
    frames: Iterable[can.Message],
    streams: Sequence[tuple[tuple[int, bool], str] | tuple[tuple[int, bool], str, str | None]],
) -> CyclePhase:
    """The cycle boundary for ``frames`` (the log's first ones), from the streams the ECU
    reads: ((frame ID, extended), name[, channel]) each; a channel (None: any) keeps the
    same ID on another bus of the log out."""
    names = _names(streams)
    hits = []
    for msg in frames:
        hit = names.get((msg.arbitration_id, bool(msg.is_extended_id)))
        if hit is None or not math.isfinite(msg.timestamp):
            continue
        name, channel = hit
        if channel is not None and str(msg.channel) != channel:
            continue
        hits.append((name, _ns_mod(msg.timestamp)))
    return _phase(hits)


def phase_of_block(frames: FrameBlock, streams: Sequence, channel_names: Sequence[str]):
    """``phase_of`` of the frames of a ``FrameBlock`` (``channel_names``: its channels'),
    the same hits in the same order, their times modulo P found in one pass of numpy."""
    names = _names(streams)
    ext = (frames.flags & EXTENDED) != 0
    fin = np.isfinite(frames.ts)
    mods = np.zeros(frames.n, np.int64)  # as _ns_mod: whole microseconds, then ns mod P
    us = frames.ts * 1e6
    small = fin & (np.abs(us) < 2.0**52)  # int64 ns; beyond (absurd stamps) Python's ints
    mods[small] = (np.rint(us[small]).astype(np.int64) * 1000) % P
    for i in np.flatnonzero(fin & ~small).tolist():
        mods[i] = _ns_mod(float(frames.ts[i]))
    keep = np.zeros(frames.n, bool)
    who = np.full(frames.n, -1, np.int64)
    order = list(names.items())
    for j, ((fid, x), (_name, channel)) in enumerate(order):
        sel = (frames.fid == fid) & (ext == x) & fin
        if channel is not None:
            sel &= np.array([n == channel for n in channel_names], bool)[frames.chan]
        keep |= sel
        who[sel] = j
    idx = np.flatnonzero(keep)
    return _phase([(order[w][1][0], m) for w, m in zip(who[idx].tolist(), mods[idx].tolist(),
                                                          strict=True)])  # fmt: skip


def _names(streams: Sequence) -> dict[tuple[int, bool], tuple[str, str | None]]:
    names: dict[tuple[int, bool], tuple[str, str | None]] = {}
    for key, name, *channel in streams:
        names[key] = (name, channel[0] if channel else None)
    return names


def _phase(hits: list[tuple[str, int]]) -> CyclePhase:
    """The boundary from each hit's (stream name, time modulo P [ns]), in the log's order."""
    sums: dict[str, complex] = {}
    counts: dict[str, int] = {}
    for name, mod in hits:
        angle = 2.0 * math.pi * mod / P
        sums[name] = sums.get(name, 0j) + cmath.exp(1j * angle)
        counts[name] = counts.get(name, 0) + 1
    phases: dict[str, int] = {}
    unsteady = []
    for name, total in sums.items():
        n = counts[name]
        if n < MIN_FRAMES or abs(total) / n < STEADY:
            unsteady.append(name)
            continue
        phases[name] = round(cmath.phase(total) / (2.0 * math.pi) * P) % P
    return CyclePhase(_largest_gap_middle(sorted(phases.values())), phases, tuple(unsteady))


def _largest_gap_middle(phases: list[int]) -> int | None:
    if not phases:
        return None
    best_gap, best_mid = -1, 0
    for i, a in enumerate(phases):
        b = phases[i + 1] if i + 1 < len(phases) else phases[0] + P
        if b - a > best_gap:
            best_gap, best_mid = b - a, (a + (b - a) // 2) % P
    return best_mid


def describe(cp: CyclePhase) -> str:
    """One line for the replay's summary."""
    if cp.boundary_ns is None:
        why = "--cycles-from-first-frame" if cp.asked else "no input stream with a steady phase"
        return f"ECU cycles from the log's first frame ({why})"
    if not cp.phases_ns:
        return f"ECU cycles end at {cp.boundary_ns / 1e6:.2f} ms of each 10 ms"
    b = cp.boundary_ns
    after = sorted(cp.phases_ns.items(), key=lambda kv: (kv[1] - b) % P)  # burst order
    ref = after[0][1]  # the burst's first sender
    spread = ", ".join(f"{name} +{((v - ref) % P) / 1e6:.1f}" for name, v in after)
    return (
        f"ECU cycles placed between the senders' bursts: {spread} ms; each cycle ends "
        f"{((cp.boundary_ns - ref) % P) / 1e6:.1f} ms after the earliest"
    )
