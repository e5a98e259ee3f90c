"""Peak memory of a ``vecu`` call in a fresh process, and long logs made from a short one.

``peak(argv, warm, setup)``: a fresh interpreter runs ``setup`` (Python: e.g. a module
constant made smaller, so a test's logs span many of its windows), then ``vecu WARM`` (the
imports, DBC parses and numba caches every later call shares; its status ``warm_rc``
must be 0, or ARGV pays for them), then ``vecu ARGV`` under ``tracemalloc``: its exit
status ``rc`` and ``peak_mb``, the largest traced memory
(numpy's buffers included) during ARGV. Memory is deterministic enough for pass/fail
against a bound; time is not, so no test here asserts on it.

``tiled(src, dst, seconds)``: a candump log of about ``seconds`` made of copies of ``src``
one after the other (each shifted by ``src``'s span and a 10 ms cycle): a log as long as
wanted, with the same frames per second as ``vecu run`` writes.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINE = re.compile(r"^\(([^)]*)\)(.*)$")
DRIVER = """
import json, sys, tracemalloc
setup, warm, argv = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
exec(setup)
from vecu.tools.cli import main
warm_rc = main(warm) if warm else 0
tracemalloc.start()
rc = main(argv)
peak = tracemalloc.get_traced_memory()[1]
tracemalloc.stop()
print(json.dumps({"rc": rc, "warm_rc": warm_rc, "peak_mb": peak / 1e6}), file=sys.__stdout__)
"""


def peak(argv: list, warm: list | None = None, setup: str = "", timeout: float = 600) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [json.dumps([str(a) for a in warm or []]), json.dumps([str(a) for a in argv])]
    proc = subprocess.run([sys.executable, "-c", DRIVER, setup, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip
    lines = proc.stdout.strip().splitlines()
    doc = json.loads(lines[-1]) if lines and lines[-1].startswith("{") else {}
    return {"rc": doc.get("rc", proc.returncode), "warm_rc": doc.get("warm_rc"),
            "peak_mb": doc.get("peak_mb"), "err": proc.stderr[-2000:]}  # fmt: skip


def tiled(src: Path, dst: Path, seconds: float) -> Path:
    parsed = []
    for line in src.read_text().splitlines():
        m = LINE.match(line)
        parsed.append((float(m.group(1)), m.group(2)))
    span = parsed[-1][0] - parsed[0][0] + 0.01
    copies = max(round(seconds / span), 1)
    with dst.open("w") as f:
        for k in range(copies):
            shift = k * span
            f.write("".join(f"({t + shift:.6f}){rest}\n" for t, rest in parsed))
    return dst
