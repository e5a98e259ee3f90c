"""Progress of long commands on stderr, and a notice while numba compiles on a cold cache.

``Progress(label, total, unit)``: on a terminal a tqdm bar; when stderr is redirected one
line every ``every_s`` seconds of wall time (``label: 42 % (4.2 of 10 s) after 12 s``) and a
last line at the end; nothing at all with ``enabled=False`` (the commands' ``--no-progress``).
``update_to(done)`` is cheap (a float compare) between lines, so loops may call it often.
``stopped`` (a callable, e.g. a ``tools.cli.shutdown.StopFlag``): when it says True at the end,
the last line says ``interrupted at`` instead of ``done,`` (a job cut short is not done).

``compile_notice(prefix, kernels)``: the numba kernels are cached per source tree
(``common.jit``); the first start after an install or an edit compiles them (45 s on a quiet
2-core box, 140 s under load): the notice says how long it took here last time, and a watch
prints a line every 10 s until the cache is written, then the duration (``compilewatch``).
Whether that is about to happen is known cheaply: a kernel is cached when its index file
(``<numba_cache_dir()>/<package path>/<module>.<function>-<line>.py<ver>.nbi``) exists.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable
from typing import IO, Any

# the kernels whose cache tells whether a command is about to compile (entry points: a
# caller is compiled together with what it calls)
KERNELS_ECU = ("ecu/runtime/cycle.ecu_cycle",)
KERNELS_CODEC = ("ecu/com/kernels.decode_frame",)
KERNELS_PLANT = (
    "plant/contract/encoder.pack_frame",
    "plant/contract/encoder.pack_frames",
    "plant/sensors/abs_wheel.abs_measure",
    "plant/sensors/suite.suite_sample",
)
KERNELS_TWOTRACK = ("plant/models/twotrack._plant_step", "plant/fused/twotrack.run_twotrack")
KERNELS_MB = ("plant/models/mb_compiled._plant_step", "plant/fused/mb.run_mb")
KERNELS_OPEN_LOOP = ("ecu/observer/uio.open_loop_step",)
KERNELS_REPLAY = (  # vecu replay's own (the block reader, timeline, cycles, CSV and log text)
    "tools/replay/candumpparse.parse_lines",
    "tools/replay/timescan.scan",
    "tools/replay/feed.own_cycles",
    "tools/replay/feed.foreign_cycles",
    "tools/replay/numtext.format_rows",
    "tools/replay/candump.frame_lines",
)


def plant_kernels(model: str) -> tuple[str, ...]:
    """The kernels a plant on vehicle model ``model`` compiles (the sensors' and the model's)."""
    own = {"mb": KERNELS_MB, "twotrack": KERNELS_TWOTRACK}.get(model, ())
    return KERNELS_PLANT + own


class Progress:
    """Progress of one job: ``update_to(done)`` as it goes, ``close()`` at the end (or use
    it as a context manager). ``total`` None: a running count without percentage."""

    def __init__(
        self,
        label: str,
        total: float | None,
        unit: str = "",
        *,
        enabled: bool = True,
        stream: IO[str] | None = None,
        every_s: float = 10.0,
        stopped: Callable[[], bool] | None = None,
    ) -> None:
        self.label = label
        self.total = total
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = every_s
        self.done = 0.0
        self.note: str | None = None
        self.stopped = stopped
        self._t0 = time.monotonic()
        self._next = self._t0 + every_s
        self._bar: Any = None
        self._closed = not enabled
        if enabled and _isatty(self.stream):
            self._bar = _tqdm(label, total, unit, self.stream)

    def update_to(self, done: float, note: str | None = None) -> None:
        """The job has reached ``done`` (in ``unit``; it never goes back); ``note``: what it
        is doing now (shown beside the bar or in the line)."""
        if self._closed or (done <= self.done and note is None):
            return
        self.done = max(self.done, min(done, self.total) if self.total is not None else done)
        if note is not None:
            self.note = note
        if self._bar is not None:
            if note is not None:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(self.done - self._bar.n)
            return
        now = time.monotonic()
        if now >= self._next:
            self._next = now + self.every_s
            self._line(now)

    def close(self) -> None:
        """End the bar (or print the last line); later calls do nothing."""
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            if self._interrupted():
                self._bar.set_postfix_str("interrupted", refresh=True)
            self._bar.close()
        elif time.monotonic() - self._t0 >= 1.0 or self.every_s <= 0:
            self._line(time.monotonic(), last=True)

    def _interrupted(self) -> bool:
        return self.stopped is not None and bool(self.stopped())

    def _line(self, now: float, last: bool = False) -> None:
        after = f"{now - self._t0:.0f} s"
        u = f" {self.unit}" if self.unit else ""
        if self.total:
            pct = 100.0 * self.done / self.total
            text = f"{pct:.0f} % ({_num(self.done)} of {_num(self.total)}{u})"
        else:
            text = f"{_num(self.done)}{u}"
        note = f"; {self.note}" if self.note and not last else ""
        head = ("interrupted at " if self._interrupted() else "done, ") if last else ""
        self.stream.write(f"{self.label}: {head}{text} after {after}{note}\n")
        self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()


def _num(v: float) -> str:
    return f"{v:.0f}" if v >= 100 or float(v).is_integer() else f"{v:.1f}"


def _isatty(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _tqdm(label: str, total: float | None, unit: str, stream: IO[str]) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # an environment without the dependency: plain lines
        return None
    digits = 0 if float(total or 0).is_integer() else 1
    fmt = (
        f"{{desc}}: {{percentage:3.0f}}%|{{bar}}| {{n:.{digits}f}}/{{total:.{digits}f}} {unit} "
        "[{elapsed}<{remaining}{postfix}]"
    )
    return tqdm(
        total=total,
        desc=label,
        unit=unit or "it",
        file=stream,
        leave=True,
        dynamic_ncols=True,
        mininterval=0.2,
        bar_format=fmt if total else None,
    )


def kernels_cold(kernels: Iterable[str]) -> bool:
    """Whether any of ``kernels`` ("pkg/module.function") has no cached machine code yet."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return False  # pure Python: nothing compiles
    from vecu.common.jit import numba_cache_dir

    try:
        root = numba_cache_dir()
        for name in kernels:
            folder, _, base = name.rpartition("/")
            if not any((root / folder).glob(f"{base}-*.nbi")):
                return True
    except OSError:
        return True
    return False


def compile_notice(
    prefix: str, kernels: Iterable[str], stream: IO[str] | None = None, every_s: float = 10.0
) -> bool:
    """When the numba kernels are about to be compiled: one line with the duration measured
    here last time, a line every ``every_s`` s while it lasts and one at its end
    (``tools.cli.compilewatch``); True if so."""
    kernels = tuple(kernels)
    if not kernels_cold(kernels):
        return False
    from vecu.common.jit import numba_cache_dir
    from vecu.tools.cli import compilewatch

    global last_watch
    out = stream if stream is not None else sys.stderr
    out.write(
        f"{prefix}: compiling the numerical kernels (first start after an install or an edit: "
        f"{compilewatch.estimate_text(prefix)}; cached for later starts in {numba_cache_dir()})\n"
    )
    out.flush()
    last_watch = compilewatch.CompileWatch(prefix, kernels, out, kernels_cold, every_s)
    return True


last_watch: Any = None  # the last compile_notice's watch (``tools.cli.compilewatch.CompileWatch``)
