"""Frames of a log grouped into the ECU's 10 ms cycles of log time, for readers that need
one continuous recording (the report of a log, identification from logs).

Cycle k runs at t_k = k P after the log's first timestamp (P = 10 ms) and takes the frames
whose time t satisfies t_(k-1) < t <= t_k, in time order: the frames that would have waited
in the receive queue when the ECU drained it at t_k. A log of ``vecu run`` stamps every frame
of its cycle k with exactly t_k (lockstep), so its cycles come out as they ran. Times are
rounded to whole microseconds (candump's resolution, ``timeline``) before binning, so float
noise of absolute timestamps (~1.6e9 s) cannot move a frame into a neighbouring cycle.

The frames come through ``timeline.Timeline`` in strict mode: a gap longer than
``timeline.DEFAULT_MAX_GAP_S``, a jump back or a non-finite timestamp is a ``UserError``
naming the frame, so no cycle ever spans a gap (memory: one cycle's frames, whatever the
log's timestamps). ``RowBlocks`` collects one row of numbers per cycle in fixed blocks
(no Python object per row).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import can
import numpy as np

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.replay.timeline import Timeline

ROW_BLOCK = 4096  # rows per block of ``RowBlocks``


def continuous_cycles(
    frames: Iterable[can.Message],
    label: str,
    needs: str,
    period_ns: int = ECU_CYCLE_NS,
) -> Iterator[tuple[int, int, list[can.Message]]]:
    """(k, t_k [ns after the first frame], frames of cycle k) for every cycle up to the last
    frame's; nothing for a log without frames. ``label`` names the log ("the log PATH") and
    ``needs`` says why a break is refused (the end of the sentence)."""
    tl = Timeline(label=label, strict=needs)
    k = 0
    group: list[can.Message] = []
    for _seg, t, msg in tl.frames(frames):
        while t > k * period_ns:
            yield k, k * period_ns, group
            group = []
            k += 1
        group.append(msg)
    if tl.segments:
        yield k, k * period_ns, group


class RowBlocks:
    """Rows of ``width`` float64 numbers appended one by one, kept in blocks of
    ``ROW_BLOCK``; ``array()`` joins them (the only copy)."""

    def __init__(self, width: int) -> None:
        self.width = width
        self._blocks: list[np.ndarray] = []
        self._n = ROW_BLOCK  # rows used of the last block (full: a new one on append)

    def append(self, *parts: np.ndarray | float) -> None:
        """One row: the concatenation of ``parts`` (arrays or numbers)."""
        if self._n == ROW_BLOCK:
            self._blocks.append(np.empty((ROW_BLOCK, self.width)))
            self._n = 0
        row, j = self._blocks[-1][self._n], 0
        for p in parts:
            a = np.atleast_1d(p)
            row[j : j + a.size] = a
            j += a.size
        self._n += 1

    def __len__(self) -> int:
        return (len(self._blocks) - 1) * ROW_BLOCK + self._n if self._blocks else 0

    def array(self) -> np.ndarray:
        if not self._blocks:
            return np.zeros((0, self.width))
        return np.concatenate([*self._blocks[:-1], self._blocks[-1][: self._n]])
