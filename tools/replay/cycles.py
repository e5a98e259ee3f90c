"""Frames of a log grouped into the ECU's 10 ms cycles of log time.

Cycle k runs at t_k = k P after the log's first timestamp (P = 10 ms) and takes the frames
whose time t satisfies t_(k-1) < t <= t_k, in file order: the frames that would have waited
in the receive queue when the ECU drained it at t_k. A log of ``vecu run`` stamps every frame
of its cycle k with exactly t_k (lockstep), so its cycles come out as they ran. Times are
rounded to whole microseconds (candump's resolution) before binning, so float noise of
absolute timestamps (~1.6e9 s) cannot move a frame into a neighbouring cycle.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import can

from ecu.runtime.clock import ECU_CYCLE_NS


def log_start(frames: list[can.Message]) -> float:
    """Timestamp of the first frame [s] (0.0 for an empty list)."""
    return float(frames[0].timestamp) if frames else 0.0


def rel_ns(msg: can.Message, t0: float) -> int:
    """Time of ``msg`` after ``t0`` in ns, rounded to the microsecond."""
    return round((msg.timestamp - t0) * 1e6) * 1000


def cycle_groups(
    frames: Iterable[can.Message], t0: float, period_ns: int = ECU_CYCLE_NS
) -> Iterator[tuple[int, int, list[can.Message]]]:
    """(k, t_k [ns after t0], frames of cycle k) for every cycle up to the last frame's."""
    k = 0
    group: list[can.Message] = []
    for msg in frames:
        t = rel_ns(msg, t0)
        while t > k * period_ns:
            yield k, k * period_ns, group
            group = []
            k += 1
        group.append(msg)
    yield k, k * period_ns, group
