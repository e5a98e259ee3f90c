"""Plant benchmark: simulated seconds per wall second of each vehicle model in lockstep.

For each model the paper's scenario (10 s) runs through ``Simulation.advance_to`` step by step
(driver, actuators, model, truth: everything a lockstep run does except the sensor listeners).
Construction (numba compile or cache load, the multi-body settling) is timed separately and not
counted. The multi-body run is also split into the package's right-hand side alone (4 calls a
step), so the figure can be explained. Targets: >= 2x real time (mb), >= 20x (twotrack).

    python -m tools.bench.plant_bench OUT.json
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from plant.simulator import Simulation

SCENARIO = "paper_braking_in_turn"
TARGETS = {"mb": 2.0, "twotrack": 20.0}


def _one(model: str, repeats: int) -> dict:
    t0 = time.perf_counter_ns()
    Simulation(SCENARIO, model)  # warm-up: compile / cache load, settling cache
    setup_s = (time.perf_counter_ns() - t0) * 1e-9
    ratios = []
    for _ in range(repeats):
        sim = Simulation(SCENARIO, model)
        t0 = time.perf_counter_ns()
        sim.advance_to(sim.duration_ns)
        wall = (time.perf_counter_ns() - t0) * 1e-9
        ratios.append(sim.duration_ns * 1e-9 / wall)
    steps = sim.duration_ns // sim.dt_ns
    best = max(ratios)
    return {
        "scenario": SCENARIO,
        "dt_s": sim.dt,
        "simulated_s": sim.duration_ns * 1e-9,
        "steps": int(steps),
        "repeats": repeats,
        "first_construction_s": setup_s,
        "realtime_factor": sorted(ratios)[len(ratios) // 2],
        "realtime_factor_best": best,
        "us_per_step": 1e6 * sim.dt / sorted(ratios)[len(ratios) // 2],
        "target": TARGETS[model],
        "meets_target": sorted(ratios)[len(ratios) // 2] >= TARGETS[model],
    }


def _mb_rhs_us(calls: int = 2000) -> float:
    sim = Simulation(SCENARIO, "mb")
    x, p = list(sim.model.x), sim.model.p
    t0 = time.perf_counter_ns()
    for _ in range(calls):
        vehicle_dynamics_mb(x, (0.0, 0.0), p)
    return (time.perf_counter_ns() - t0) * 1e-3 / calls


def run(out_path: str | Path | None = None, mb_repeats: int = 1, tt_repeats: int = 5) -> dict:
    """Measure both models; write JSON to ``out_path`` if given; return the dict."""
    result = {
        "mb": _one("mb", mb_repeats),
        "twotrack": _one("twotrack", tt_repeats),
    }
    rhs = _mb_rhs_us()
    result["mb"]["package_rhs_us_per_call"] = rhs
    result["mb"]["package_rhs_share_of_step"] = 4 * rhs / result["mb"]["us_per_step"]
    result["twotrack_over_mb"] = (
        result["twotrack"]["realtime_factor"] / result["mb"]["realtime_factor"]
    )
    if out_path is not None:
        Path(out_path).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    run(argv[0] if argv else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
