"""Simulation loop: lockstep time, listeners, records, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.plant import truth as T
from vecu.plant.models import VehicleModel
from vecu.plant.simulator import Simulation


@pytest.mark.parametrize("model", ["twotrack", "mb"])
def test_same_seed_gives_bit_identical_truth(model):
    runs = []
    for _ in range(2):
        sim = Simulation("paper_braking_in_turn", model, seed=7)
        rows = []
        sim.add_step_listener(lambda tr, t_ns, rows=rows: rows.append(tr.copy()))
        sim.advance_to(1_500_000_000 if model == "mb" else sim.duration_ns)
        runs.append(np.array(rows))
    assert runs[0].shape[0] > 1000
    assert runs[0].tobytes() == runs[1].tobytes()


def test_advance_to_steps_whole_steps_and_calls_listeners_every_step():
    sim = Simulation("step_steer", "twotrack")
    seen: list[int] = []
    sim.add_step_listener(lambda tr, t_ns: seen.append(t_ns))
    assert sim.t_ns == 0 and not sim.finished and sim.dt_ns == 1_000_000
    sim.advance_to(10_500_000)  # 10.5 ms: ten whole steps
    assert sim.t_ns == 10_000_000 and seen == [k * 1_000_000 for k in range(1, 11)]
    truth = sim.truth
    sim.advance_to(10**12)  # never past the end
    assert sim.finished and sim.t_ns == sim.duration_ns
    assert sim.truth is truth  # the same vector, updated in place
    n = len(seen)
    sim.advance_to(10**12)
    assert len(seen) == n


def test_listener_sees_the_live_truth_of_that_step():
    sim = Simulation("accel_then_brake", "twotrack")
    vx: list[float] = []
    sim.add_step_listener(lambda tr, t_ns: vx.append(tr[T.VX]))
    sim.advance_to(100_000_000)
    assert len(vx) == 100 and vx[-1] == sim.truth[T.VX] and vx[-1] > vx[0]


def test_run_samples_at_the_requested_rate():
    sim = Simulation("step_steer", "twotrack")
    rec = sim.run(rate_hz=100.0)
    assert set(rec) == {*T.NAMES, "t"}
    n = round(sim.scenario.duration * 100) + 1
    assert all(v.shape == (n,) for v in rec.values())
    assert np.allclose(np.diff(rec["t"]), 0.01) and rec["t"][0] == 0.0
    assert rec["vx"][0] == pytest.approx(sim.scenario.initial_speed)


def test_default_scenario_and_step():
    sim = Simulation(model="twotrack")
    assert sim.scenario.name == "paper_braking_in_turn" and sim.dt == 1e-3
    assert sim.duration_ns == 10_000_000_000


@pytest.mark.parametrize("model", ["twotrack", "mb"])
def test_models_implement_the_interface(model):
    sim = Simulation("step_steer", model)
    assert isinstance(sim.model, VehicleModel) and sim.model.name == model
    assert sim.truth.shape == (T.N_TRUTH,) and sim.truth.dtype == np.float64
