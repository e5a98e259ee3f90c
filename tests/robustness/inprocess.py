"""``vecu`` called in this process the way a user's shell would see it, for the property test
of the command line (``test_property_cli.py``; imported with ``sys.path``): bounded in time
(a timer) and in memory (the address space capped, the peak of resident memory measured),
with stdout and stderr encoded as a real process's and every log record and warning a real
process would print counted as a line of stderr."""

from __future__ import annotations

import contextlib
import io
import logging
import os
import resource
import signal
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from robust_helpers import WATCH

from vecu.tools.cli import main

CALL_TIMEOUT_S = 300.0  # [s] a cold numba cache compiles in the first call (minutes when busy)
AS_HEADROOM = 2 << 30  # [bytes] address space a call may add
OURS = ("vecu",)  # our package's loggers (vecu.tools..., vecu.ecu...)


class WorkReached(BaseException):
    """The command got past its inputs to the work ``propcases.WORK`` cuts off."""


class CallTimeout(BaseException):
    pass


@dataclass
class Outcome:
    rc: int | None
    out: str
    err: str
    lines: list[str] = field(default_factory=list)  # stderr as a real process shows it
    foreign: list[str] = field(default_factory=list)  # warnings, others' log records
    peak: int = 0  # [bytes] resident memory added at the peak
    reached: bool = False
    raised: BaseException | None = None


def _status(key: str) -> int:
    """A size of /proc/self/status in bytes (0 where there is none)."""
    with contextlib.suppress(OSError), open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    return 0


@contextlib.contextmanager
def _memory_bound(box: Outcome):
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _status("VmSize") + AS_HEADROOM
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    with contextlib.suppress(OSError):  # the peak from here on
        Path("/proc/self/clear_refs").write_text("5")
    rss0 = _status("VmRSS")
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        box.peak = max(_status("VmHWM") - rss0, 0)


@contextlib.contextmanager
def _timer(seconds: float):
    def expire(*_):
        raise CallTimeout(f"the call ran longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.lines: list[str] = []
        self.foreign: list[str] = []  # of loggers not ours (cantools, python-can, numba)

    def emit(self, record: logging.LogRecord) -> None:
        line = f"{record.levelname} {record.name}: {record.getMessage()}"
        self.lines.append(line)
        if record.name.split(".")[0] not in OURS:
            self.foreign.append(line)


def call(argv: list[str], cwd: Path, timeout: float = CALL_TIMEOUT_S) -> Outcome:
    """``vecu ARGV`` in this process, in ``cwd``, bounded in time and memory."""
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="strict")
    err = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="backslashreplace")
    box = Outcome(None, "", "")
    records = _Records()
    root = logging.getLogger()
    here = os.getcwd()
    root.addHandler(records)
    os.chdir(cwd)
    try:
        with warnings.catch_warnings(record=True) as shown:
            warnings.resetwarnings()  # Python's defaults, not the test run's "error"
            warnings.simplefilter("default")
            for cat in (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                        ResourceWarning):  # fmt: skip
                warnings.simplefilter("ignore", cat)
            with (contextlib.redirect_stdout(out), contextlib.redirect_stderr(err),
                  _memory_bound(box), _timer(timeout)):  # fmt: skip
                try:
                    box.rc = main(argv)
                except SystemExit as exc:
                    box.rc = exc.code if isinstance(exc.code, int) else 2
                except WorkReached:
                    box.rc, box.reached = 0, True
                except BaseException as exc:  # a traceback on a real stderr
                    box.raised = exc
    finally:
        os.chdir(here)
        root.removeHandler(records)
    for s in (out, err):
        s.flush()
    box.out = out.buffer.getvalue().decode("utf-8", "replace")
    box.err = err.buffer.getvalue().decode("utf-8", "replace")
    lines = [ln for ln in box.err.splitlines() if ln.strip() and not any(w in ln for w in WATCH)]
    shown_lines = [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in shown]
    box.lines = lines + records.lines + shown_lines
    box.foreign = shown_lines + records.foreign
    return box
