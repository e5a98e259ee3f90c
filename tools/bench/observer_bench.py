"""Benchmark of one observer step: compiled vs py_func vs pure Python vs a naive numpy version.

Not a test: it measures ratios within one run on this machine and writes JSON.

    python -m vecu.tools.bench.observer_bench OUT.json [--repeats N]

Variants (paper mode, explicit Euler, 1 ms, a steady braking-in-turn operating point):
    compiled          ``observer_step`` called from Python (includes numba's ~0.2-0.5 us dispatch)
    compiled_n1000    ``observer_substeps(n=1000)`` in one call, reported per step (no dispatch)
    py_func           ``observer_step.py_func``: the top-level source uncompiled, inner kernels
                      still compiled (what ``.py_func`` gives)
    pure_python       the whole step uncompiled (a subprocess with NUMBA_DISABLE_JIT=1)
    numpy             ``tools.bench.observer_numpy``: a straightforward numpy formulation
Each sample is one timed call (``time.perf_counter_ns``, whose own cost is measured and reported
as ``clock_overhead_ns`` and subtracted); medians and p99 in microseconds.

``accuracy(...)`` (``--accuracy``) also runs the observer offline (no CAN) against the plant's
multi-body model (``plant.simulator.Simulation``) and its sensor models, 100 Hz input frames
held for 10 x 1 ms substeps as the ECU runs them, and reports ``tools.rig.metrics.paper_metrics``
next to the SPEC targets.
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

from vecu.ecu.observer import (
    MODE_EXTENDED,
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
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.params import P_PITCH_GRAD, P_ROLL_GRAD
from vecu.tools.bench.observer_numpy import numpy_observer_step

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
        "import json, sys; from vecu.tools.bench.observer_bench import _pure_child; "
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


def accuracy(
    scenario: str = "paper_braking_in_turn",
    sensors: str = "realistic",
    mode: int = MODE_PAPER,
    params: str = "cr_vehicle2",
    t_skip: float = 1.0,
    seed: int = 0,
) -> dict:
    """Observer vs the multi-body plant: paper metrics after ``t_skip`` [s] (initial transient).

    The observer starts from the measured speed with T^ = 0 and sees only the sensor frames.
    psi^ is compared as an increment from t_skip (it is open loop from its own start).
    """
    from vecu.plant import truth as TR
    from vecu.plant.sensors import slots as MS
    from vecu.plant.sensors.config import SensorConfig
    from vecu.plant.sensors.suite import SensorSuite
    from vecu.plant.simulator import Simulation
    from vecu.tools.rig.metrics import compare_to_targets, paper_metrics

    p = load_params(params).to_array()
    if sensors != "realistic":
        # Ideal accelerometers carry no gravity of the body's roll/pitch: nothing to remove.
        p[P_ROLL_GRAD] = p[P_PITCH_GRAD] = 0.0
    sim = Simulation(scenario, model="mb", seed=seed)
    cfg = SensorConfig.realistic() if sensors == "realistic" else SensorConfig.ideal()
    suite = SensorSuite(cfg, seed=seed)
    sim.add_step_listener(suite.on_plant_step)
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, p, sim.truth[TR.VX])
    frame_ns = 10_000_000
    n = sim.duration_ns // frame_ns
    keys = ["vx", "vy", "yaw_rate", "yaw", "sideslip"]
    keys += [f"{q}_{w}" for q in ("fx", "fy", "fz", "torque") for w in TR.WHEELS]
    tru = np.zeros((n, len(keys)))
    est = np.zeros((n, len(keys)))
    t = np.zeros(n)
    idx = [TR.NAMES.index(k) for k in keys]
    for i in range(n):
        m = suite.sample(sim.t_ns)
        u[S.OMEGA : S.OMEGA + 4] = m[MS.WS : MS.WS + 4]  # NaN (no edge yet) -> held estimate
        swa = m[MS.SWA]
        steering_to_road_wheel(swa if np.isfinite(swa) else 0.0, p, u)
        u[S.AX], u[S.AY], u[S.YAW_RATE] = m[MS.AX], m[MS.AY], m[MS.YAW_RATE]
        observer_substeps(x, u, p, 1e-3, 10, mode, y)
        sim.advance_to((i + 1) * frame_ns)
        t[i] = sim.t_ns * 1e-9
        tru[i] = sim.truth[idx]
        est[i, :5] = x[S.VX], x[S.VY], x[S.R], x[S.PSI], y[S.SIDESLIP]
        est[i, 5:] = np.concatenate(
            [x[S.FX : S.FX + 4], x[S.FY : S.FY + 4], y[S.FZ : S.FZ + 4], x[S.T : S.T + 4]]
        )
    keep = t >= t_skip
    td = {k: tru[keep, j] for j, k in enumerate(keys)}
    ed = {k: est[keep, j] for j, k in enumerate(keys)}
    ed["yaw"] = ed["yaw"] - ed["yaw"][0] + td["yaw"][0]
    met = paper_metrics(td, ed)
    return {
        "scenario": scenario,
        "sensors": sensors,
        "mode": "extended" if mode else "paper",
        "params": params,
        "t_skip_s": t_skip,
        "metrics": met,
        "targets": [
            {"key": k, "measured": v, "target": tg, "met": ok}
            for k, v, tg, ok in compare_to_targets(met)
        ],
    }


def cycle_costs(repeats: int, ov: float) -> dict:
    """One 10 ms observer cycle per mode, as the ECU calls it (paper: 10 Euler steps of 1 ms;
    ekf: one ``ekf_cycle``: 15 scalar updates, the 26 x 26 covariance propagated, 10 mean
    steps), at the same operating point."""
    from vecu.ecu.observer import MODE_EKF
    from vecu.ecu.observer.ekf import ekf_cycle

    x, u, p, y = _setup()
    out = {}
    out["cycle_paper"] = _stats(
        _samples(lambda: observer_substeps(x, u, p, 1e-3, 10, MODE_PAPER, y), repeats, ov)
    )
    xe = new_state()
    ekf_cycle(xe, u, p, y, False)
    out["cycle_ekf"] = _stats(_samples(lambda: ekf_cycle(xe, u, p, y, False), repeats, ov))
    out["cycle_ekf"]["vs_paper"] = out["cycle_ekf"]["median_us"] / out["cycle_paper"]["median_us"]
    out["cycle_ekf"]["mode"] = MODE_EKF
    return out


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
    res.update(cycle_costs(max(repeats // 10, 200), ov))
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
    ap.add_argument(
        "--accuracy",
        action="store_true",
        help="also run the observer against the multi-body plant (paper metrics, both modes)",
    )
    args = ap.parse_args(argv)
    res = run(None, args.repeats)
    if args.accuracy:
        res["accuracy"] = [
            accuracy(sensors=sens, mode=mode)
            for sens in ("ideal", "realistic")
            for mode in (MODE_PAPER, MODE_EXTENDED)
        ]
    args.out.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    summary = {k: res[k]["median_us"] for k in ("compiled", "compiled_n1000", "numpy")}
    sys.stdout.write(json.dumps(summary) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
