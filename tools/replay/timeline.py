"""A log's timestamps made safe: segments, a small reordering window, nothing unbounded.

``Timeline.frames(msgs)`` streams (segment, t_ns, msg): each frame with its time after its
segment's first frame [ns, rounded to the microsecond as ``cycles.rel_ns``], in time order.
A new segment starts (and the replay re-initialises the ECU there) at

- a frame whose timestamp is not finite (NaN, inf): the frame is dropped and counted;
- a jump forward of more than ``max_gap_s`` (two recordings concatenated, a pause of the
  logger): the gap costs nothing, no cycle is run inside it;
- a jump backward of more than ``reorder_s``.

Frames late by at most ``reorder_s`` (a few ms: several buses merged into one file, USB
adapters' buffers) are put back in time order and counted (``reordered``). A log that goes
backward again and again (reversed, shuffled) is not a log to replay: after
``ORDER_CHECK_FRAMES`` frames, more than ``MAX_BACKWARD_FRACTION`` of them starting a
segment is a ``UserError`` asking to sort it. Memory is bounded: only the frames inside the
reordering window are held.

Timestamps that stand still (more than ``STILL_FRAMES`` frames in a row with one timestamp:
an all-zero log, a logger that wrote no time) are a ``UserError`` naming the first of them:
there is no time to run cycles on. Negative timestamps are times like any other (relative to
the first frame, as every time here). ``strict`` (what the caller cannot do across a break,
e.g. "the report draws one continuous run"): the first break of any kind (a gap, a jump
back, a non-finite timestamp) is a ``UserError`` naming the frame (1-based, in file order)
and the jump, for a reader that needs one continuous recording.
"""

from __future__ import annotations

import math
from bisect import insort
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vecu.tools.cli.errors import UserError

if TYPE_CHECKING:
    import can

DEFAULT_MAX_GAP_S = 3.0  # [s] a longer silence splits the log
DEFAULT_REORDER_S = 0.005  # [s] frames late by up to this are sorted back into place
ORDER_CHECK_FRAMES = 200
MAX_BACKWARD_FRACTION = 0.01
SEGMENTS_LISTED = 50  # the summary lists the first ones
STILL_FRAMES = 200  # frames in a row with one timestamp (a busy bus: ~10 per ms stamp)


@dataclass
class Segment:
    index: int
    reason: str  # why it starts: "start", "gap", "backward", "non-finite"
    t0: float  # [s] log timestamp of its earliest frame (where its cycles start)
    first_frame: int  # index of that frame in the file
    frames: int = 0
    t_last: float = math.nan  # [s] log timestamp of its last frame
    cycles: int = 0  # set by the replay loop
    jump_s: float = 0.0  # [s] the time jump that started it (0 for the first)

    def doc(self) -> dict:
        return {
            "index": self.index,
            "reason": self.reason,
            "jump_s": self.jump_s,
            "t0": self.t0,
            "duration_s": self.t_last - self.t0 if self.frames else 0.0,
            "first_frame": self.first_frame,
            "frames": self.frames,
            "cycles": self.cycles,
        }


class Timeline:
    """Splits a stream of frames into time-ordered segments (see the module docstring)."""

    def __init__(
        self,
        max_gap_s: float = DEFAULT_MAX_GAP_S,
        reorder_s: float = DEFAULT_REORDER_S,
        *,
        label: str = "the log",
        strict: str | None = None,
    ) -> None:
        if not (math.isfinite(max_gap_s) and max_gap_s > 0):
            raise UserError(f"--max-gap must be a positive number of seconds, got {max_gap_s}")
        self.max_gap_s, self.reorder_s = float(max_gap_s), float(reorder_s)
        self.label, self.strict = label, strict
        self.segments: list[Segment] = []
        self.frames_read = 0
        self.nonfinite = 0  # frames dropped for a NaN/inf timestamp
        self.reordered = 0  # frames put back into time order
        self.backward_jumps = 0
        self.gaps = 0

    def frames(self, msgs: Iterable[can.Message]) -> Iterator[tuple[int, int, can.Message]]:
        pending: deque[tuple[float, int, can.Message]] = deque()
        seg: Segment | None = None
        newest = -math.inf
        broken = False
        window, max_gap = self.reorder_s, self.max_gap_s
        still, still_ts = 0, math.nan  # frames in a row with the timestamp still_ts
        for i, msg in enumerate(msgs):
            self.frames_read = i + 1
            ts = msg.timestamp
            if not math.isfinite(ts):
                if self.strict is not None:
                    self._refuse(f"frame {i + 1} has the timestamp {ts} (not a time)")
                self.nonfinite += 1
                broken = True
                continue
            if ts == still_ts:
                still += 1
                if still > STILL_FRAMES:
                    raise UserError(
                        f"{self.label}: frames {i + 2 - still} to {i + 1} all have the "
                        f"timestamp {ts:.6f} s: its time stands still (all zero?), there is "
                        "no time to run cycles on; record it with timestamps"
                    )
            else:
                still, still_ts = 1, ts
            reason = None
            if seg is None:
                reason = "start"
            elif broken:
                reason = "non-finite"
            elif ts > newest + max_gap:
                reason = "gap"
                self.gaps += 1
            elif ts < newest - window:
                reason = "backward"
                self.backward_jumps += 1
                self._check_order(i + 1)
            if reason is not None and reason != "start" and self.strict is not None:
                self._refuse(self._break(i, ts, newest, reason))
            if reason is not None:
                while pending:
                    yield self._out(seg, pending.popleft())
                jump = 0.0 if seg is None else ts - newest
                seg = Segment(len(self.segments), reason, ts, i, jump_s=jump)
                self.segments.append(seg)
                newest, broken = ts, False
                pending.append((ts, i, msg))
                continue
            if ts >= newest:
                newest = ts
                pending.append((ts, i, msg))
            else:
                self.reordered += 1
                insort(pending, (ts, i, msg), key=lambda e: (e[0], e[1]))
            limit = newest - window
            while pending[0][0] < limit:
                yield self._out(seg, pending.popleft())
        while pending:
            yield self._out(seg, pending.popleft())
        self._check_order(max(self.frames_read, ORDER_CHECK_FRAMES), minimum=3)

    def _out(self, seg: Segment, entry: tuple[float, int, can.Message]):
        ts, i, msg = entry
        if seg.frames == 0:  # the cycle grid starts at the segment's earliest frame
            seg.t0, seg.first_frame = ts, i
        seg.frames += 1
        seg.t_last = ts  # frames leave in time order
        return seg.index, round((ts - seg.t0) * 1e6) * 1000, msg

    def _break(self, i: int, ts: float, newest: float, reason: str) -> str:
        if reason == "non-finite":
            return f"frame {i + 1} follows frames with a timestamp that is not a time"
        jump = ts - newest
        what = f"{jump:.3g} s after" if jump > 0 else f"{-jump:.3g} s before"
        limit = f"a gap longer than {self.max_gap_s:g} s" if jump > 0 else "time going back"
        return f"frame {i + 1} (t = {ts:.6f} s) comes {what} the frame before it ({limit})"

    def _refuse(self, what: str) -> None:
        raise UserError(f"{self.label}: {what}; {self.strict}")

    def _check_order(self, n: int, minimum: int = 0) -> None:
        jumps = self.backward_jumps
        if n >= ORDER_CHECK_FRAMES and jumps > max(minimum, MAX_BACKWARD_FRACTION * n):
            raise UserError(
                f"the log's timestamps go backward {jumps} times in its first "
                f"{self.frames_read} frames: it is not in time order (reversed or shuffled); "
                "sort it by time first (a candump log: sort -n)"
            )

    def doc(self) -> dict:
        return {
            "count": len(self.segments),
            "max_gap_s": self.max_gap_s,
            "reorder_window_s": self.reorder_s,
            "frames_nonfinite_time": self.nonfinite,
            "frames_reordered": self.reordered,
            "backward_jumps": self.backward_jumps,
            "gaps": self.gaps,
            "list": [s.doc() for s in self.segments[:SEGMENTS_LISTED]],
        }
