"""Process set-up for real-time loops, done once at start (openpilot's way).

Every real-time entry point (``vecu ecu``, ``vecu plant`` in real time, ``vecu run
--realtime``, hil-check's rig, the benchmarks' real-time children) runs its loop inside

    with realtime(priority, cpu) as setup:   # after the warm-up, before the first deadline
        loop()

``prepare_realtime`` collects the garbage once and moves every object allocated so far out
of the collector's generations (``gc.freeze``): a later collection visits only objects made
after it. Measured on the embedded run (plant + ECU, ~1.7e5 objects): a full collection
takes 150-190 ms unfrozen (15-19 missed 10 ms cycles) and 0.01 ms frozen, so the
thresholds are left as they are (tuning them buys nothing once the heap is frozen). It
optionally pins the process to one CPU (``cpu``) and asks for SCHED_FIFO at ``priority``
(1-99); a step the OS refuses is reported in the returned dict, never raised: the loop
still runs, with more jitter. ``release_realtime`` (the context manager's exit) undoes it
all for a process that goes on (a test, a lockstep run after a real-time one): unfreeze,
the previous scheduler and CPU set. Lockstep runs never call either.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager

log = logging.getLogger(__name__)

_saved: list[dict] = []  # one entry per prepare not yet released (innermost last)


def prepare_realtime(priority: int | None = None, cpu: int | None = None) -> dict[str, str]:
    """Freeze the heap; optionally SCHED_FIFO ``priority`` and affinity to ``cpu``.

    Returns what was done, step by step ("gc", "affinity", "scheduler").
    """
    saved: dict = {}
    done: dict[str, str] = {}
    gc.collect()
    gc.freeze()
    done["gc"] = f"frozen {gc.get_freeze_count()} objects"
    if cpu is not None:
        try:
            saved["affinity"] = os.sched_getaffinity(0)
            os.sched_setaffinity(0, {cpu})
            done["affinity"] = f"cpu {cpu}"
        except (OSError, AttributeError, ValueError) as exc:
            saved.pop("affinity", None)
            done["affinity"] = f"refused ({exc})"
    if priority is not None:
        try:
            saved["scheduler"] = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            done["scheduler"] = f"SCHED_FIFO {priority}"
        except (OSError, AttributeError, ValueError) as exc:
            saved.pop("scheduler", None)
            done["scheduler"] = f"refused ({exc})"
    _saved.append(saved)
    for k, v in done.items():
        log.info("real-time set-up: %s %s", k, v)
    return done


def release_realtime() -> None:
    """Undo the innermost ``prepare_realtime``; the outermost one also unfreezes the heap."""
    if not _saved:
        return
    saved = _saved.pop()
    if "scheduler" in saved:
        policy, param = saved["scheduler"]
        try:
            os.sched_setscheduler(0, policy, param)
        except OSError as exc:
            log.warning("could not restore the scheduler: %s", exc)
    if "affinity" in saved:
        try:
            os.sched_setaffinity(0, saved["affinity"])
        except OSError as exc:
            log.warning("could not restore the CPU affinity: %s", exc)
    if not _saved:
        gc.unfreeze()


@contextmanager
def realtime(priority: int | None = None, cpu: int | None = None) -> Iterator[dict[str, str]]:
    """``prepare_realtime`` on entry, ``release_realtime`` on exit; yields what was done."""
    done = prepare_realtime(priority, cpu)
    try:
        yield done
    finally:
        release_realtime()


def refusals(setup: dict[str, str]) -> list[str]:
    """One sentence per step of ``setup`` that the OS refused (for the CLI to print)."""
    return [
        f"real-time set-up: {step} {what}; running without it"
        for step, what in setup.items()
        if what.startswith("refused")
    ]


def add_realtime_arguments(parser: argparse.ArgumentParser) -> None:
    """``--rt-priority`` and ``--cpu`` for a command with a real-time loop."""
    g = parser.add_argument_group("real-time process set-up")
    g.add_argument(
        "--rt-priority",
        type=_priority,
        metavar="1-99",
        help="run the loop at SCHED_FIFO with this priority (needs CAP_SYS_NICE or "
        "LimitRTPRIO; if refused, a note and the normal scheduler). Default: normal",
    )
    g.add_argument(
        "--cpu",
        type=_cpu,
        metavar="N",
        help="pin the process to CPU N (default: any CPU)",
    )


def _priority(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if not 1 <= v <= 99:
        raise argparse.ArgumentTypeError(f"must be an integer from 1 to 99, got {text!r}")
    return v


def _cpu(text: str) -> int:
    """A CPU of this machine, 0 .. cpu_count - 1 (a larger one overflowed the affinity mask)."""
    top = (os.cpu_count() or 4096) - 1
    try:
        v = int(text)
    except ValueError:
        v = -1
    if not 0 <= v <= top:
        raise argparse.ArgumentTypeError(f"must be a CPU number 0 .. {top}, got {text!r}")
    return v
