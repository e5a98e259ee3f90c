"""``vecu warmup``: compile (or load) every numba kernel the shipped commands use, once.

Each part is the smallest piece of work of the commands that need it, run once: whatever
it calls is compiled (the first time) and cached by ``common.jit`` in the key folder of this
source tree (``numba_cache_dir()``); nothing it computes is kept. ``warm(parts)`` is also
what a campaign's workers run before the campaign's clock starts
(``tools.campaign.engine.warm_workers``).

A warmup that ran every part leaves ``MARKER`` beside the kernels: the parts, the
duration, the cached index files and the CPU the code was made for (numba's own "magic
tuple": target triple, CPU name, features). ``warm_state()`` reads it back: the cache is
warm while every listed file is there and the CPU is the same, so a second ``vecu warmup``
answers in well under a second without loading anything. The key folder changes with any
source edit or another numba, so an old marker is never read for new sources.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vecu.tools.cli import progress
from vecu.tools.cli.errors import UserError

NAME = "warmup"
HELP = "compile the numba kernels now: after an install, before a campaign, in an image build"
MARKER = "warmup.json"  # in common.jit.numba_cache_dir()
PREFIX = "vecu warmup"

# part -> what it covers (the commands that use it); run in this order. The two plant
# runs compile the ECU cycle, the codec, the E2E checks, the sensors and the broadcaster
# with their own model.
PARTS: dict[str, str] = {
    "twotrack": "ECU cycle, codec, sensors, two-track plant (run, ecu, replay, dump, campaign)",
    "mb": "multi-body plant (run, plant, hil-check, identify: the default model)",
    "report": "open-loop model of the report (report, run without --no-report)",
    "decoder": "frame decoder of logs and tools (replay, dump, identify --log, fmu)",
    "replay": "replay's block reader, timeline, ECU cycles on blocks, CSV text (replay)",
}
DURATION_S = 0.05  # [s] simulated by each plant part: five ECU cycles
# part -> its entry kernels (the lists the commands' compile notices look at): the part is
# cold while one of them has no cache index. An index holds the signatures compiled so far:
# the decoder's own signatures beside the ECU's are not seen (a few seconds to compile).
ENTRIES: dict[str, tuple[str, ...]] = {
    "twotrack": progress.KERNELS_ECU + progress.plant_kernels("twotrack"),
    "mb": progress.KERNELS_ECU + progress.plant_kernels("mb"),
    "report": progress.KERNELS_OPEN_LOOP,
    "decoder": progress.KERNELS_CODEC,
    "replay": progress.KERNELS_REPLAY + progress.KERNELS_ECU + progress.KERNELS_CODEC,
}

DESCRIPTION = """\
Compile every numerical kernel the vecu commands use (the ECU cycle and its codec,
sensors and both plants, the report's open-loop model, the replay's block reader and
cycles) and keep the machine code in the cache, so that no later command waits for
numba. The first start after an install, an upgrade or an edit of the sources otherwise
compiles inside that command (about 45 s on a quiet 2-core box, up to 3x that under load);
`vecu warmup` does it up front, with a line every 10 s while it compiles, and says what it
did and how long it took. Run again on a warm cache it only says so (in about a second)
and compiles nothing.

When to run it:
  after `pip install`     so that the first `vecu run` starts at once
  before a campaign       `vecu campaign` has every worker load or compile the kernels
                          before its clock starts, and its summary gives that time apart
                          from the runs'; workers on other hosts compile each for itself
                          unless `vecu warmup` ran there first (same install, same cache)
  in a Docker image       compile at build time into a cache inside the image, with code
                          for any x86-64 CPU (numba's own switch; without the host's own
                          extensions, but a host with another CPU would compile again):
                            ENV VECU_CACHE_DIR=/opt/vecu-cache NUMBA_CPU_NAME=generic
                            RUN vecu warmup
                          (ENV keeps both set where the image runs, as they must be)

The cache: $VECU_CACHE_DIR, else $XDG_CACHE_HOME/vecu, else ~/.cache/vecu; under it
numba/<key>/, where the key is a hash of the sources and numba's version (an edit compiles
afresh). `rm -rf ~/.cache/vecu/numba` clears it.

Examples:
  vecu warmup                    # compile (or find warm) everything
  vecu warmup --check            # exit 0 when warm, 1 when a command would compile
  vecu warmup --only twotrack    # what a campaign of two-track runs needs
  VECU_CACHE_DIR=/opt/vecu-cache vecu warmup

Exit status: 0 warm (now or already); 1 with --check when not warm; 2 a wrong option, or
a cache folder that cannot be written.
"""


@dataclass
class PartResult:
    part: str
    seconds: float  # [s] wall time of the part (compiling or loading)
    compiled: int  # kernels compiled by this part (their cache index written; 0: all loaded)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--check", action="store_true",
                   help="only say whether the cache is warm (exit 0) or not (exit 1); "
                   "compiles nothing")  # fmt: skip
    p.add_argument("--only", type=_parts, metavar="PART[,PART...]",
                   help="only these parts: " + "; ".join(f"{k}: {v}" for k, v in PARTS.items())
                   + " (default: all)")  # fmt: skip


def _parts(text: str) -> tuple[str, ...]:
    """``--only``: known part names, comma-separated, in ``PARTS`` order."""
    names = {w.strip() for w in text.split(",")} - {""}
    if not names or names - set(PARTS):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a list of parts; give one or more of {', '.join(PARTS)}, "
            "comma-separated"
        )
    return tuple(p for p in PARTS if p in names)


# --- the cache and its marker -------------------------------------------------------------
def cache_dir() -> Path:
    """This source tree's kernel folder (``common.jit.numba_cache_dir``; imports numba)."""
    from vecu.common.jit import numba_cache_dir

    return numba_cache_dir()


def cached_files(root: Path | None = None) -> dict[str, int]:
    """The kernels' cache index files (``.nbi``) under ``root``, relative to it: their
    modification time [ns] (an index is rewritten when a signature is added)."""
    root = cache_dir() if root is None else root
    try:
        return {p.relative_to(root).as_posix(): p.stat().st_mtime_ns for p in root.rglob("*.nbi")}
    except OSError:
        return {}


def target() -> list[str]:
    """What numba makes code for here: (triple, CPU name, features), as its cache keys it."""
    from numba.core.registry import cpu_target

    return [str(v) for v in cpu_target.target_context.codegen().magic_tuple()]


def warm_state(parts: Iterable[str] = PARTS) -> dict[str, Any] | None:
    """The marker when every one of ``parts`` is cached for this CPU, else None."""
    root = cache_dir()
    try:
        doc = json.loads((root / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or not set(parts) <= set(doc.get("parts") or ()):
        return None
    if doc.get("target") != target() or doc.get("python") != _python():
        return None
    files = doc.get("files")
    if not isinstance(files, list) or not files or not all((root / f).is_file() for f in files):
        return None
    return doc


def _python() -> str:
    return f"{sys.version_info.major}.{sys.version_info.minor}"


def _write_marker(root: Path, results: list[PartResult]) -> None:
    """Add ``results`` to the marker (written whole under a temporary name, then renamed)."""
    path = root / MARKER
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {}
    if not isinstance(old, dict) or old.get("target") != target():
        old = {}
    parts = dict(old.get("parts") or {})
    for r in results:
        parts[r.part] = {"seconds": round(r.seconds, 1), "compiled": r.compiled}
    doc = {
        "parts": parts,
        "files": sorted(cached_files(root)),  # the names
        "target": target(),
        "python": _python(),
        "written": time.strftime("%Y-%m-%d %H:%M:%S"),
    }
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        tmp.replace(path)
    except OSError:
        tmp.unlink(missing_ok=True)  # a marker that cannot be written costs a reload next time


def _check_writable(root: Path) -> None:
    import tempfile

    try:
        root.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=root).close()
    except OSError as exc:
        raise UserError(
            f"cannot write the kernel cache in {root} ({exc.strerror or exc}); set "
            "VECU_CACHE_DIR to a writable folder"
        ) from None


# --- the parts ----------------------------------------------------------------------------
def _plant_run(model: str) -> None:
    from vecu.tools.rig.embedded import EmbeddedRun

    # the lockstep bus (campaign) and the virtual bus (vecu run) call the same kernels
    EmbeddedRun(model=model, duration=DURATION_S, bus="lockstep").run()


def _report() -> None:
    from vecu.ecu import observer
    from vecu.tools.report.openloop import OpenLoop

    bo = OpenLoop()  # the report's parameters, with its RK4 integrator
    observer.observer_init(bo.x, bo.p, 20.0)
    observer.steering_to_road_wheel(0.0, bo.p, bo.u)
    observer.open_loop_step(bo.x, bo.torque, bo.u, bo.p, 0.001, bo.y)


def _decoder() -> None:
    import numpy as np

    from vecu import dbc
    from vecu.ecu.com.codec import Codec

    # the ECU's cycle decodes inside its own kernel; the tools call the codec from Python
    # with the frame as their readers give it, one compiled signature each
    codec = Codec.from_dbc([dbc.path(dbc.TRUTH)], require_cycle_time=False)
    frame = bytes(8)
    codec.decode(0, np.frombuffer(frame, np.uint8))  # read-only: replay's truth, identify
    codec.decode(0, np.frombuffer(bytearray(frame), dtype=np.uint8), 0)  # dump
    codec.decode(0, bytearray(frame), 0)  # the FMU, its own frames


def _replay() -> None:
    from vecu.tools.replay.warm import warm_replay

    warm_replay()  # a synthetic log replayed as ours and as another car's (tools.replay.warm)


_WORK: dict[str, Callable[[], None]] = {
    "twotrack": lambda: _plant_run("twotrack"),
    "mb": lambda: _plant_run("mb"),
    "report": _report,
    "decoder": _decoder,
    "replay": _replay,
}


def warm(
    parts: Iterable[str] = PARTS, say: Callable[[PartResult], None] | None = None
) -> list[PartResult]:
    """Run each of ``parts`` once in this process: its kernels are compiled (and cached) or
    loaded from the cache; ``say`` is told each part's result as it ends. The marker adds
    the parts run (``warm_state`` reads it back)."""
    root = cache_dir()
    results = []
    for part in parts:
        before = cached_files(root)
        t0 = time.perf_counter()
        _WORK[part]()
        after = cached_files(root)
        written = sum(before.get(f) != t for f, t in after.items())  # new, or a new signature
        res = PartResult(part, time.perf_counter() - t0, written)
        results.append(res)
        if say is not None:
            say(res)
    if os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0"):
        _write_marker(root, results)
    return results


# --- the command --------------------------------------------------------------------------
def _ago(written: str) -> str:
    try:
        then = time.mktime(time.strptime(written, "%Y-%m-%d %H:%M:%S"))
    except (TypeError, ValueError):
        return "earlier"
    s = max(0.0, time.time() - then)
    for unit, size in (("d", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s / size:.0f} {unit} ago"
    return f"{s:.0f} s ago"


def _kernels(n: int) -> str:
    return f"{n} kernel{'s' if n != 1 else ''}"


def _said(res: PartResult) -> None:
    what = PARTS[res.part]
    if res.compiled:
        print(f"{PREFIX}: {what}: {_kernels(res.compiled)} compiled in {res.seconds:.1f} s",
              flush=True)  # fmt: skip
    else:
        print(f"{PREFIX}: {what}: loaded from the cache in {res.seconds:.1f} s", flush=True)


def parts_cold(parts: Iterable[str]) -> bool:
    """Whether some of ``parts`` has an entry kernel without a cache index (``ENTRIES``)."""
    return progress.kernels_cold(k for p in parts for k in ENTRIES[p])


@contextlib.contextmanager
def compile_watch(prefix: str, where: str) -> Iterator[Any]:
    """The notice "compiling the numerical kernels ``where``" with the duration measured
    last time, a line every 10 s while the block runs and "compiled in N s" at its end (N
    recorded for the next notice: ``tools.cli.compilewatch``), all on stderr; an exception, or
    ``stop()`` on the watch the block gets, ends it without that line."""
    from vecu.tools.cli import compilewatch

    print(f"{prefix}: compiling the numerical kernels {where} "
          f"({compilewatch.estimate_text(prefix)})", file=sys.stderr, flush=True)  # fmt: skip
    done = threading.Event()
    watch = compilewatch.CompileWatch(prefix, (), sys.stderr, lambda _k: not done.is_set())
    try:
        yield watch
    except BaseException:
        watch.stop()
        raise
    done.set()
    watch.join(5.0)


def warm_here(prefix: str, parts: Iterable[str]) -> float:
    """In this process, when some of ``parts`` is cold: compile them, watched; [s] the
    time it took (0.0: all cached, nothing run)."""
    parts = tuple(parts)
    if not parts_cold(parts):
        return 0.0
    t0 = time.perf_counter()
    with compile_watch(prefix, "once here, for the workers to load"):
        warm(parts)
    return time.perf_counter() - t0


def run(args: argparse.Namespace) -> int:
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        print(f"{PREFIX}: NUMBA_DISABLE_JIT is set: the kernels run as pure Python, nothing "
              "to compile")  # fmt: skip
        return 0
    t0 = time.perf_counter()
    parts = args.only or tuple(PARTS)
    root = cache_dir()
    state = warm_state(parts)
    if state is not None:
        took = sum(state["parts"][p].get("seconds", 0.0) for p in parts)
        print(f"{PREFIX}: kernels warm: {len(state['files'])} cached in {root} (by vecu "
              f"warmup {_ago(state.get('written'))}, which took {took:.0f} s); nothing to do "
              f"({time.perf_counter() - t0:.1f} s)")  # fmt: skip
        return 0
    if args.check:
        print(f"{PREFIX}: not warm: the next command compiles its kernels (cache {root}); "
              "run vecu warmup")  # fmt: skip
        return 1
    _check_writable(root)
    before = cached_files(root)
    if parts_cold(parts):
        with compile_watch(PREFIX, f"into {root}"):
            warm(parts, say=_said)
    else:  # every entry cached by other commands: loading takes seconds, no watch
        warm(parts, say=_said)
    after = cached_files(root)
    compiled = sum(before.get(f) != t for f, t in after.items())  # a kernel once, all parts
    did = f"{_kernels(compiled)} compiled" if compiled else "every kernel loaded from the cache"
    print(f"{PREFIX}: done in {time.perf_counter() - t0:.0f} s ({did}): {len(after)} kernels "
          f"cached in {root}; later commands load them at start")  # fmt: skip
    return 0
