"""Plant benchmark: simulated seconds per wall second of each vehicle model in lockstep.

For each model the paper's scenario (10 s, vehicle 2) runs through ``Simulation.advance_to``
(driver, actuators, model, truth: everything a lockstep run does except the sensor listeners;
on the compiled models whole batches of steps in one kernel, ``plant.fused``). Construction
(numba compile or cache load, the multi-body settling) is timed separately and not counted.
Targets: >= 100x real time (mb: issue 25's goal), >= 2x (mb_cr), >= 20x (twotrack).

The multi-body model runs on both paths, measured in the same run: ``mb`` (compiled,
``plant.models.mb_compiled``) and ``mb_cr`` (the CommonRoad package, ``plant.models.multibody``),
each at three levels, so that the ratio and what is left of the plant's time can be read:
    model    ``model.step`` alone, replaying the commands recorded from a run
    sim      ``Simulation.advance_to``: driver, actuators, model (the figure above)
    plant    the whole plant of a lockstep run: sim, the realistic sensor suite at every step
             (toothed-wheel ABS edges), its 100 Hz samples and the broadcaster encoding every
             input and truth frame (onto a bus that drops them)
and, for mb only, plant and ECU together (``tools.rig.embedded.EmbeddedRun`` in lockstep, the
realistic sensors, truth frames on, no log): ``embedded`` on the copy-free lockstep bus (what
campaigns use), ``embedded_virtual`` on python-can's virtual bus (what ``vecu run`` uses).
Each level gives ``*_us_per_step`` (wall per 1 ms plant step), so the cost of each part is the
difference of two levels: the model (model), the controls and batching (sim - model), the
sensors and the broadcaster (plant - sim), the ECU and the bus (embedded - plant).
``compiled_over_package`` gives mb / mb_cr per level (``_cpu``: per CPU second of the process,
steadier on a shared box). The package's right-hand side alone is also timed (4 calls a
step), so that the package figure can be explained.

``crosscheck()`` runs every shipped scenario on vehicles 1-3, full length, on both multi-body
paths and reports the largest truth deviation per quantity against ``TRUTH_TOLERANCES``
(``tests/plant_models/test_mb_compiled.py`` runs a shorter set of the same).

    python -m vecu.tools.bench.plant_bench [OUT.json]
    python -m vecu.tools.bench.plant_bench --crosscheck [OUT.json]
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.models.base import Command, ModelRangeError
from vecu.plant.simulator import Simulation
from vecu.tools.buses.drop import DropBus

SCENARIO = "paper_braking_in_turn"
# [sim s / wall s] mb: issue 25's goal for the multi-body plant (SPEC's lockstep figure, with
# the ECU, is 5x); mb_cr: the package path's former target; twotrack: the lighter model's
TARGETS = {"mb": 100.0, "mb_cr": 2.0, "twotrack": 20.0}
LEVELS = ("model", "sim", "plant")
# Largest |compiled - package| allowed per truth quantity over a whole run (SI units); both
# paths evaluate the same floating-point expressions, so they agree bit for bit in practice.
TRUTH_TOLERANCES = {
    "vx": 1e-6, "vy": 1e-6, "yaw_rate": 1e-6, "yaw": 1e-6, "sideslip": 1e-6,  # m/s, rad(/s)
    "ax": 1e-5, "ay": 1e-5, "roll": 1e-6, "pitch": 1e-6,  # m/s^2, rad
    "pos_x": 1e-5, "pos_y": 1e-5, "swa": 1e-9,  # m, rad
    "omega": 1e-5, "delta": 1e-9,  # rad/s, rad
    "fx": 1e-3, "fy": 1e-3, "fz": 1e-3, "torque": 1e-3,  # N, N m
}  # fmt: skip


def _median(v: list[float]) -> float:
    return sorted(v)[len(v) // 2]


def _plant_loop(model: str, end_s: float | None = None):
    """(run, simulated ns): a callable running the whole plant of a lockstep run (to
    ``end_s`` [s], None: the scenario's end)."""
    from vecu import dbc
    from vecu.plant.broadcaster import Broadcaster
    from vecu.plant.contract.encoder import Encoder
    from vecu.plant.sensors import SensorSuite

    sim = Simulation(SCENARIO, model)
    suite = SensorSuite(seed=0)
    suite.attach(sim)
    inputs = Encoder.from_dbc(dbc.path(dbc.INPUTS))
    truth = Encoder.from_dbc(dbc.path(dbc.TRUTH))
    bus = DropBus()
    bcast = Broadcaster(bus, suite, inputs, truth)
    end = sim.duration_ns if end_s is None else round(end_s * 1e9)

    def run() -> None:
        while (t := bcast.next_due_ns()) < end:
            sim.advance_to(t)
            bcast.send_due(t, sim.truth)
        bus.shutdown()

    return run, end


def _embedded_loop(model: str, bus: str, end_s: float | None = None):
    """(run, simulated ns): plant and ECU of ``vecu run`` in lockstep on ``bus``, no log."""
    from vecu.tools.rig.embedded import EmbeddedRun

    er = EmbeddedRun(SCENARIO, model=model, bus=bus, duration=end_s)
    return (lambda: er.run()), er.sim.duration_ns


def _commands(model: str) -> list[Command]:
    """The actuator commands of one run of the scenario, one ``Command`` per step."""
    sim = Simulation(SCENARIO, model)
    out = []
    while not sim.finished:
        sim.step()
        c, cmd = sim.cmd, Command()
        cmd.swa = c.swa
        for a, b in ((cmd.delta, c.delta), (cmd.drive, c.drive), (cmd.brake, c.brake)):
            a[:] = b
        out.append(cmd)
    return out


def _model_loop(model: str, cmds: list[Command]):
    sim = Simulation(SCENARIO, model)  # a fresh, settled model
    step, dt = sim.model.step, sim.dt

    def run() -> None:
        for cmd in cmds:
            step(dt, cmd)

    return run, len(cmds) * sim.dt_ns


def _sim_loop(model: str):
    sim = Simulation(SCENARIO, model)
    return (lambda: sim.advance_to(sim.duration_ns)), sim.duration_ns


def _timed(make, repeats: int) -> tuple[list[float], list[float]]:
    """Real-time factors of ``repeats`` fresh runs (``make()`` -> (run, simulated ns)): per
    wall second and per CPU second of this process (the box is shared: CPU time is what a
    run costs, wall time what it took beside the other load)."""
    wall, cpu = [], []
    for _ in range(repeats):
        run, sim_ns = make()
        t0, c0 = time.perf_counter_ns(), time.process_time_ns()
        run()
        wall.append(sim_ns / (time.perf_counter_ns() - t0))
        cpu.append(sim_ns / max(time.process_time_ns() - c0, 1))
    return wall, cpu


def _one(model: str, repeats: int, levels=("sim",)) -> dict:
    t0 = time.perf_counter_ns()
    sim = Simulation(SCENARIO, model)  # warm-up: compile / cache load, settling cache
    setup_s = (time.perf_counter_ns() - t0) * 1e-9
    ratios, cpu = _timed(lambda: _sim_loop(model), repeats)
    rt = _median(ratios)
    out = {
        "scenario": SCENARIO,
        "dt_s": sim.dt,
        "simulated_s": sim.duration_ns * 1e-9,
        "steps": int(sim.duration_ns // sim.dt_ns),
        "repeats": repeats,
        "first_construction_s": setup_s,
        "realtime_factor": rt,
        "realtime_factor_best": max(ratios),
        "realtime_factor_cpu": _median(cpu),
        "us_per_step": 1e6 * sim.dt / rt,
        "target": TARGETS[model],
        "meets_target": rt >= TARGETS[model],
    }
    cmds = _commands(model) if "model" in levels else []
    loops = {
        "model": lambda: _model_loop(model, cmds),
        "plant": lambda: _plant_loop(model),
        "embedded": lambda: _embedded_loop(model, "lockstep"),
        "embedded_virtual": lambda: _embedded_loop(model, "virtual"),
    }
    if "plant" in levels:
        _plant_loop(model, 0.05)[0]()  # warm-up: the sensor and codec kernels
    if "embedded" in levels:
        _embedded_loop(model, "lockstep", 0.05)[0]()  # warm-up: the ECU's kernels
    for level in loops:
        if level in levels:
            wall, cpu = _timed(loops[level], repeats)
            out[f"{level}_realtime_factor"] = _median(wall)
            out[f"{level}_realtime_factor_cpu"] = _median(cpu)
            out[f"{level}_us_per_step"] = 1e6 * sim.dt / _median(wall)
    return out


def _mb_rhs_us(calls: int = 2000) -> float:
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    sim = Simulation(SCENARIO, "mb_cr")
    x, p = list(sim.model.x), sim.model.p
    t0 = time.perf_counter_ns()
    for _ in range(calls):
        vehicle_dynamics_mb(x, (0.0, 0.0), p)
    return (time.perf_counter_ns() - t0) * 1e-3 / calls


def run(
    out_path: str | Path | None = None,
    mb_repeats: int = 3,
    tt_repeats: int = 5,
    cr_repeats: int = 1,
) -> dict:
    """Measure the models; write JSON to ``out_path`` if given; return the dict."""
    result = {
        "mb": _one("mb", mb_repeats, (*LEVELS, "embedded", "embedded_virtual")),
        "mb_cr": _one("mb_cr", cr_repeats, LEVELS),
        "twotrack": _one("twotrack", tt_repeats),
    }
    rhs = _mb_rhs_us()
    result["mb_cr"]["package_rhs_us_per_call"] = rhs
    result["mb_cr"]["package_rhs_share_of_step"] = 4 * rhs / result["mb_cr"]["us_per_step"]
    key = {
        "model": "model_realtime_factor",
        "sim": "realtime_factor",
        "plant": "plant_realtime_factor",
    }
    mb, cr = result["mb"], result["mb_cr"]
    result["compiled_over_package"] = {lv: mb[key[lv]] / cr[key[lv]] for lv in LEVELS}
    result["compiled_over_package_cpu"] = {
        lv: mb[f"{key[lv]}_cpu"] / cr[f"{key[lv]}_cpu"] for lv in LEVELS
    }
    result["twotrack_over_mb"] = (
        result["twotrack"]["realtime_factor"] / result["mb"]["realtime_factor"]
    )
    if out_path is not None:
        Path(out_path).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


# --- cross-check of the two multi-body paths ------------------------------------------------
def record_truth(
    scenario: str, model: str, vehicle: int, duration: float | None = None
) -> tuple[np.ndarray, str | None]:
    """Truth rows at every plant step (row 0 the start) of ``scenario`` on ``vehicle``, up to
    ``duration`` [s] (None: the scenario's); and the ``ModelRangeError`` text if one ended it."""
    sc = dataclasses.replace(scenarios.load(scenario), vehicle=vehicle)
    sim = Simulation(sc, model)
    end = sim.duration_ns if duration is None else min(sim.duration_ns, round(duration * 1e9))
    rows = [sim.truth.copy()]
    try:
        while sim.t_ns + sim.dt_ns <= end:
            sim.step()
            rows.append(sim.truth.copy())
    except ModelRangeError as exc:
        return np.array(rows), str(exc)
    return np.array(rows), None


def truth_deviation(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Largest |a - b| per ``TRUTH_TOLERANCES`` quantity (per-wheel slots pooled); inf when the
    runs differ in length or one is not finite where the other is."""
    if a.shape != b.shape:
        return dict.fromkeys(TRUTH_TOLERANCES, float("inf"))
    d = np.abs(a - b)
    d[np.isnan(d) & ~(np.isnan(a) & np.isnan(b))] = np.inf
    d[np.isnan(d)] = 0.0
    out: dict[str, float] = {}
    for k, name in enumerate(T.NAMES):
        q = name.rsplit("_", 1)[0] if name[-2:] in T.WHEELS else name
        out[q] = max(out.get(q, 0.0), float(d[:, k].max()))
    return out


def crosscheck(vehicles=(1, 2, 3), duration: float | None = None) -> dict:
    """Every shipped scenario on ``vehicles``, ``mb`` against ``mb_cr``: deviations, verdict."""
    cases = []
    for vehicle in vehicles:
        for name in scenarios.names():
            a, err_a = record_truth(name, "mb", vehicle, duration)
            b, err_b = record_truth(name, "mb_cr", vehicle, duration)
            dev = truth_deviation(a, b)
            ok = all(dev[q] <= tol for q, tol in TRUTH_TOLERANCES.items())
            ok = ok and (err_a is None) == (err_b is None)
            cases.append(
                {
                    "scenario": name,
                    "vehicle": vehicle,
                    "steps": len(a) - 1,
                    "bit_identical": bool(np.array_equal(a, b)),
                    "max_deviation": dev,
                    "range_error": [err_a, err_b],
                    "within_tolerance": bool(ok),
                }
            )
    return {
        "tolerances": TRUTH_TOLERANCES,
        "cases": cases,
        "all_within_tolerance": all(c["within_tolerance"] for c in cases),
        "all_bit_identical": all(c["bit_identical"] for c in cases),
    }


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--crosscheck":
        res = crosscheck()
        out = argv[1] if len(argv) > 1 else None
        if out is not None:
            Path(out).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        return 0 if res["all_within_tolerance"] else 1
    run(argv[0] if argv else None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
