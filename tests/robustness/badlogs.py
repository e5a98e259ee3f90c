"""Bad logs of our bus for the robustness tests, made from one short ``vecu run`` log
(candump -L): timestamps edited (gaps, NaN, all zero, going back), .asc/.blf copies cut
short or with flipped bytes; and ``measured``: a ``vecu`` call in a fresh process with its
peak of traced memory and its wall time."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINE = re.compile(r"^\(([^)]*)\)(.*)$")

# a call of vecu in a fresh process: a warm-up call on a good log (imports, numba cache),
# then the measured call under tracemalloc; address space capped so a runaway allocation
# ends in a MemoryError rather than taking the machine's memory
DRIVER = """
import json, resource, sys, time, tracemalloc
resource.setrlimit(resource.RLIMIT_AS, (AS_BYTES, AS_BYTES))
from vecu.tools.cli import main
warm, argv = json.loads(sys.argv[1]), json.loads(sys.argv[2])
if warm:
    main(warm)
tracemalloc.start()
t0 = time.perf_counter()
try:
    rc = main(argv)
except MemoryError:
    rc = "MemoryError"
wall = time.perf_counter() - t0
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
print(json.dumps({"rc": rc, "peak_mb": peak / 1e6, "wall_s": wall}), file=sys.__stdout__)
"""
AS_LIMIT = 6 << 30  # [bytes] of address space for the measured process (numba maps ~1 GB)


def edit_times(src: Path, dst: Path, stamp: Callable[[int, float], float | str]) -> Path:
    """A copy of the candump log ``src`` with each frame i's timestamp t replaced by
    ``stamp(i, t)`` (a number, or a text such as "nan")."""
    out = []
    for i, line in enumerate(src.read_text().splitlines()):
        m = LINE.match(line)
        t = stamp(i, float(m.group(1)))
        out.append(f"({t if isinstance(t, str) else f'{t:.6f}'}){m.group(2)}")
    dst.write_text("\n".join(out) + "\n")
    return dst


def frames_in(path: Path) -> int:
    return len(path.read_text().splitlines())


def measured(warm: list[str] | None, argv: list[str], cwd: Path, timeout: float = 300) -> dict:
    """``vecu ARGV`` in a fresh process (after ``vecu WARM`` there): its exit status ``rc``,
    ``peak_mb`` of memory traced during ARGV, ``wall_s``, and its ``out`` and ``err``."""
    code = DRIVER.replace("AS_BYTES", str(AS_LIMIT))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-c", code, json.dumps(warm or []), json.dumps([str(a) for a in argv])],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else "{}"
    try:
        doc = json.loads(last)
    except json.JSONDecodeError:
        doc = {}
    return {"rc": doc.get("rc", proc.returncode), **doc, "out": proc.stdout, "err": proc.stderr}
