"""The live table of ``vecu dump --table`` (in the spirit of ``cantools monitor``).

One row per message seen: ID, name, frame count, rate (frames per second over the last
``RATE_WINDOW_S`` of frame timestamps), the last E2E verdict, the E2E state and how many
frames failed the check; below it the latest value of every signal. ``render()`` returns the
whole table as a string (testable); the command prints it after an ANSI clear (``CLEAR``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import can

from vecu.tools.inspect.decoder import Decoded
from vecu.tools.inspect.lines import format_value

CLEAR = "\x1b[2J\x1b[H"
RATE_WINDOW_S = 2.0
_BAD = ("ERROR", "WRONGSEQUENCE", "BAD_LENGTH", "OUT_OF_RANGE", "REPEATED")


@dataclass
class _Row:
    fid: int
    extended: bool
    name: str | None
    count: int = 0
    bad: int = 0
    verdict: str | None = None
    state: str | None = None
    signals: list = field(default_factory=list)
    times: deque = field(default_factory=lambda: deque(maxlen=4096))

    def rate(self) -> float:
        t = self.times
        if len(t) < 2 or t[-1] <= t[0]:
            return 0.0
        return (len(t) - 1) / (t[-1] - t[0])


class MonitorTable:
    """Latest value per signal, message rates and E2E state of everything seen."""

    def __init__(self) -> None:
        self.rows: dict[tuple[int, bool], _Row] = {}
        self.frames = 0

    def update(self, msg: can.Message, dec: Decoded) -> None:
        if msg.is_error_frame:
            return
        key = (msg.arbitration_id, msg.is_extended_id)
        row = self.rows.get(key)
        if row is None:
            row = self.rows[key] = _Row(msg.arbitration_id, msg.is_extended_id, dec.name)
        self.frames += 1
        row.count += 1
        ts = msg.timestamp or 0.0
        row.times.append(ts)
        while len(row.times) > 2 and ts - row.times[0] > RATE_WINDOW_S:
            row.times.popleft()
        if dec.verdict is not None:
            row.verdict, row.state = dec.verdict, dec.state
            if dec.verdict in _BAD:
                row.bad += 1
        if dec.signals:
            row.signals = dec.signals

    def render(self, title: str = "vecu dump") -> str:
        lines = [
            f"{title}: {self.frames} frames, {len(self.rows)} IDs",
            f"{'ID':>8}  {'message':<22} {'count':>7} {'rate/Hz':>8}  {'E2E':<14} "
            f"{'state':<8} {'bad':>5}",
        ]
        for key in sorted(self.rows):
            r = self.rows[key]
            fid = f"{r.fid:08X}" if r.extended else f"{r.fid:03X}"
            lines.append(
                f"{fid:>8}  {(r.name or '?'):<22} {r.count:>7} {r.rate():>8.1f}  "
                f"{(r.verdict or '-'):<14} {(r.state or '-'):<8} {r.bad:>5}"
            )
            for name, v, unit in r.signals:
                lines.append(f"{'':>10}{name:<28} {format_value(v, unit)}")
        return "\n".join(lines) + "\n"
