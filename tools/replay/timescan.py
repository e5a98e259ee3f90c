"""The timeline's rules over a block of timestamps, compiled (``tools.replay.timeline``).

``scan(ts, fidx, st, seg_of, events, ...)`` walks a block's timestamps in file order with
the state ``st`` carried from the block before and applies exactly ``Timeline.frames``'s
rules to each: a non-finite timestamp is dropped (``seg_of = -1``) and breaks the segment;
a frame after a silence longer than ``max_gap`` [s], or earlier than the newest by more than
``window`` [s], or the first after a non-finite one, starts a segment (an event: frame,
reason, jump [s]); a frame late by at most ``window`` is counted as reordered. It stops at
the first frame that is an error (``E_*``: time standing still, a log out of order, a break
in strict mode) and returns (frames done, error code). The frames' order and cycle times are
the caller's (``blocktime``): this only decides, frame by frame, what the rules decide.

State ``st`` (float64): ``S_OPEN`` a segment is open, ``S_NEWEST`` [s] its newest timestamp,
``S_BROKEN`` a non-finite timestamp since, ``S_STILL``/``S_STILL_TS`` the run of one
timestamp, ``S_NSEG`` segments so far, ``S_LIMIT`` [s] the open segment's emission limit
(newest - window after its last frame that was no break; -inf before), counters
``S_BACKWARD``, ``S_GAPS``, ``S_NONFINITE``, ``S_REORDERED``, ``S_READ`` (frames read).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel

(S_OPEN, S_NEWEST, S_BROKEN, S_STILL, S_STILL_TS, S_NSEG, S_LIMIT, S_BACKWARD, S_GAPS,
 S_NONFINITE, S_REORDERED, S_READ) = range(12)  # fmt: skip
N_STATE = 12
R_START, R_GAP, R_BACKWARD, R_NONFINITE = range(4)
REASONS = ("start", "gap", "backward", "non-finite")
E_NONE, E_STILL, E_ORDER, E_STRICT_NONFINITE, E_STRICT_BREAK = range(5)


def new_state() -> np.ndarray:
    st = np.zeros(N_STATE)
    st[S_NEWEST] = -math.inf
    st[S_STILL_TS] = math.nan
    st[S_LIMIT] = -math.inf
    return st


@kernel
def scan(ts, fidx, st, seg_of, events, max_gap, window, still_frames, order_frames,
         max_backward, strict) -> tuple[int, int, int]:  # fmt: skip
    """(frames done, error code, events written) of the block ``ts`` (see the docstring)."""
    ne = 0
    for i in range(ts.size):
        t = ts[i]
        st[S_READ] = fidx[i] + 1
        if not math.isfinite(t):
            if strict:
                return i, E_STRICT_NONFINITE, ne
            st[S_NONFINITE] += 1
            st[S_BROKEN] = 1.0
            seg_of[i] = -1
            continue
        if t == st[S_STILL_TS]:
            st[S_STILL] += 1
            if st[S_STILL] > still_frames:
                return i, E_STILL, ne
        else:
            st[S_STILL] = 1.0
            st[S_STILL_TS] = t
        newest = st[S_NEWEST]
        reason = -1
        if st[S_OPEN] == 0:
            reason = R_START
        elif st[S_BROKEN] != 0:
            reason = R_NONFINITE
        elif t > newest + max_gap:
            reason = R_GAP
            st[S_GAPS] += 1
        elif t < newest - window:
            reason = R_BACKWARD
            st[S_BACKWARD] += 1
            n = st[S_READ]
            if n >= order_frames and st[S_BACKWARD] > max(0.0, max_backward * n):
                return i, E_ORDER, ne
        if reason >= 0:
            if reason != R_START and strict:
                return i, E_STRICT_BREAK, ne
            events[ne, 0] = i
            events[ne, 1] = reason
            events[ne, 2] = 0.0 if st[S_OPEN] == 0 else t - newest
            ne += 1
            st[S_OPEN] = 1.0
            st[S_NEWEST] = t
            st[S_BROKEN] = 0.0
            st[S_LIMIT] = -math.inf
            st[S_NSEG] += 1
            seg_of[i] = int(st[S_NSEG]) - 1
            continue
        if t >= newest:
            st[S_NEWEST] = t
        else:
            st[S_REORDERED] += 1
        seg_of[i] = int(st[S_NSEG]) - 1
        st[S_LIMIT] = st[S_NEWEST] - window
    return ts.size, E_NONE, ne
