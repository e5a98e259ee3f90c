"""Benchmark of one observer step: compiled vs py_func vs pure Python vs a naive numpy version.

Not a test: it measures ratios within one run on this machine and writes JSON.

    python -m tools.bench.observer_bench OUT.json [--repeats N]

Variants (paper mode, explicit Euler, 1 ms, a steady braking-in-turn operating point):
    compiled          ``observer_step`` called from Python (includes numba's ~0.2-0.5 us dispatch)
    compiled_n1000    ``observer_substeps(n=1000)`` in one call, reported per step (no dispatch)
    py_func           ``observer_step.py_func``: the top-level source uncompiled, inner kernels
                      still compiled (what ``.py_func`` gives)
    pure_python       the whole step uncompiled (a subprocess with NUMBA_DISABLE_JIT=1)
    numpy             ``tools.bench.observer_numpy``: a straightforward numpy formulation
Each sample is one timed call (``time.perf_counter_ns``, whose own cost is measured and reported
as ``clock_overhead_ns`` and subtracted); medians and p99 in microseconds.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ecu.observer import (
    MODE_PAPER,
    load_params,
    new_input,
    new_output,
    new_state,
    observer_init,
    observer_step,
    observer_substeps,
    steering_to_road_wheel,
)
from ecu.observer import slots as S
from tools.bench.observer_numpy import numpy_observer_step

TARGET_MEDIAN_US = 3.0  # SPEC section 5: observer step <= 3 us median (compiled)


def _setup() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p = load_params("cr_vehicle2").to_array()
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, p, 19.0)
    steering_to_road_wheel(0.42, p, u)
    u[S.OMEGA : S.OMEGA + 4] = [54.1, 55.9, 54.3, 55.6]
    u[S.AX], u[S.AY], u[S.YAW_RATE] = -3.0, 3.6, 0.19
    observer_substeps(x, u, p, 1e-3, 2000, MODE_PAPER, y)  # settle at the operating point
    return x, u, p, y


def _clock_overhead_ns(n: int = 20000) -> float:
    clock = time.perf_counter_ns
    s = np.empty(n)
    for i in range(n):
        t0 = clock()
        s[i] = clock() - t0
    return float(np.median(s))


def _samples(fn: Callable[[], object], repeats: int, overhead: float) -> np.ndarray:
    clock = time.perf_counter_ns
    for _ in range(min(100, repeats)):
        fn()
    s = np.empty(repeats)
    for i in range(repeats):
        t0 = clock()
        fn()
        s[i] = clock() - t0
    return np.maximum(s - overhead, 0.0)


def _stats(ns: np.ndarray, per: int = 1) -> dict[str, float]:
    us = ns / 1000.0 / per
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "min_us": float(us.min()),
        "samples": int(us.size),
    }


def _pure_python(repeats: int) -> dict[str, float]:
    """Time the fully uncompiled step in a subprocess (NUMBA_DISABLE_JIT=1)."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    root = Path(__file__).resolve().parents[2]
    env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    code = (
        "import json, sys; from tools.bench.observer_bench import _pure_child; "
        f"print(json.dumps(_pure_child({repeats})))"
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        cwd=root,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def _pure_child(repeats: int) -> dict[str, float]:
    x, u, p, y = _setup()
    ov = _clock_overhead_ns()
    return _stats(_samples(lambda: observer_step(x, u, p, 1e-3, MODE_PAPER, y), repeats, ov))


def run(out_path: str | Path | None = None, repeats: int = 20000) -> dict:
    """Run all variants; returns the result dict and writes it as JSON to ``out_path``."""
    x, u, p, y = _setup()
    ov = _clock_overhead_ns()
    res: dict = {
        "benchmark": "observer_step",
        "machine": platform.platform(),
        "python": sys.version.split()[0],
        "clock_overhead_ns": ov,
        "target_median_us": TARGET_MEDIAN_US,
    }
    res["compiled"] = _stats(
        _samples(lambda: observer_step(x, u, p, 1e-3, MODE_PAPER, y), repeats, ov)
    )
    n = 1000
    res["compiled_n1000"] = _stats(
        _samples(lambda: observer_substeps(x, u, p, 1e-3, n, MODE_PAPER, y), 200, ov), per=n
    )
    res["compiled_n1000"]["note"] = "per step, one call of observer_substeps(n=1000)"
    slow = max(repeats // 20, 50)
    pyf = observer_step.py_func
    res["py_func"] = _stats(_samples(lambda: pyf(x, u, p, 1e-3, MODE_PAPER, y), slow, ov))
    xn = x.copy()
    res["numpy"] = _stats(_samples(lambda: numpy_observer_step(xn, u, p, 1e-3), slow, ov))
    res["pure_python"] = _pure_python(max(repeats // 50, 50))
    base = res["compiled"]["median_us"]
    per_step = res["compiled_n1000"]["median_us"]
    res["speedup_vs_compiled_call"] = {
        k: res[k]["median_us"] / base for k in ("py_func", "pure_python", "numpy")
    }
    res["speedup_vs_compiled_per_step"] = {
        k: res[k]["median_us"] / per_step for k in ("py_func", "pure_python", "numpy")
    }
    res["meets_target"] = base <= TARGET_MEDIAN_US
    if out_path is not None:
        Path(out_path).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="JSON output file")
    ap.add_argument("--repeats", type=int, default=20000)
    args = ap.parse_args(argv)
    res = run(args.out, args.repeats)
    summary = {k: res[k]["median_us"] for k in ("compiled", "compiled_n1000", "numpy")}
    sys.stdout.write(json.dumps(summary) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
