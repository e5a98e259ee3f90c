"""The mapped inputs of a foreign log as 100 Hz series, without running the ECU.

``input_series(frames, mapping, db)`` streams the log through the same ``Timeline`` and
``ForeignConverter`` as the replay and returns, per 10 ms cycle, the held value of every
observer input and reference in the observer's units (rad/s, m/s^2, rad; wheel speeds as
magnitudes), plus what was seen of each message. Segments are joined with one NaN row
between them, so a derivative never spans a break. Memory: 8 bytes per input per cycle
(an hour: 30 MB for the eight inputs).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

import can
import numpy as np

from vecu.ecu.com.codec import Codec
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.mapping.convert import ForeignConverter, Stream
from vecu.tools.replay.timeline import Timeline

P = ECU_CYCLE_NS


@dataclass
class Series:
    t: np.ndarray  # [s] after the log's first frame (NaN on segment breaks)
    values: dict[str, np.ndarray]  # input or reference name -> held value per cycle
    streams: list[Stream] = field(default_factory=list)
    ids_seen: Counter = field(default_factory=Counter)
    frames_read: int = 0


def input_series(frames: Iterable[can.Message], mapping, db, inputs: Codec) -> Series:
    conv = ForeignConverter(mapping, db, inputs)
    names = [*mapping.inputs, *mapping.reference]
    parts: list[np.ndarray] = []
    tl = Timeline()
    ids: Counter = Counter()
    seg_cur, t_off, k_last = -1, 0.0, 0
    covered = [0]  # cycles taken so far (the streams' clock: segments end to end)

    def take(k_end: int) -> None:
        b = conv.take(k_end)
        if b.n <= 0:
            return
        covered[0] += b.n
        rows = np.empty((b.n, 1 + len(names)))
        rows[:, 0] = t_off + (b.k0 + np.arange(b.n)) * P * 1e-9
        rows[:, 1 : 1 + len(mapping.inputs)] = np.array(b.values).T if b.values else np.nan
        for j, r in enumerate(mapping.reference):
            rows[:, 1 + len(mapping.inputs) + j] = b.refs[r]
        parts.append(rows)

    for seg, t_ns, msg in tl.frames(frames):
        if seg != seg_cur:
            if seg_cur >= 0:
                take(k_last + 1)
                conv.reset()
                parts.append(np.full((1, 1 + len(names)), np.nan))
            seg_cur = seg
            t_off = tl.segments[seg].t0 - tl.segments[0].t0
            t_cov = covered[0] * P * 1e-9
        ids[(msg.arbitration_id, msg.is_extended_id)] += 1
        k = -(-t_ns // P) if t_ns > 0 else 0
        if k >= conv.k_next + 4096:
            take(k)
        conv.accept(msg, k, t_cov + t_ns * 1e-9)
        k_last = k
    if seg_cur >= 0:
        take(k_last + 1)
    table = np.concatenate(parts) if parts else np.zeros((0, 1 + len(names)))
    return Series(
        t=table[:, 0],
        values={n: table[:, 1 + i] for i, n in enumerate(names)},
        streams=conv.streams,
        ids_seen=ids,
        frames_read=tl.frames_read,
    )
