"""The compiled driver, actuators and plant batches (issue 25) against the Python before them.

(a) The command of every step (driver + actuators, ``Simulation.step``'s compiled part) is the
    former per-step Python's (``reference_control``), bit for bit, on every shipped scenario,
    both compiled models and an open-loop pedal program.
(b) A batch of steps in one kernel (``plant.fused``) gives the same truth, driver, actuator
    and sensor state as ``step`` called as often; a step the model refuses is its own error.
(c) Each kernel runs unchanged as Python (``py_func``) with the same results.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.plant_models.reference_control import ReferenceControl
from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.actuators import actuator_update
from vecu.plant.driver import driver_update, interp_table, sine_dwell
from vecu.plant.fused import fused_runner
from vecu.plant.fused.control import control_step
from vecu.plant.models.base import ModelRangeError
from vecu.plant.scenarios import LongitudinalSegment
from vecu.plant.sensors import SensorSuite
from vecu.plant.sensors.config import PRESETS
from vecu.plant.simulator import Simulation

CAP_NS = 4_000_000_000  # [ns] of each scenario for the step-by-step comparisons


def _cases():
    for name in scenarios.names():
        for model in ("mb", "twotrack"):
            yield pytest.param(name, model, id=f"{name}-{model}")


def _commands_equal(sim: Simulation, ref: ReferenceControl, end_ns: int) -> int:
    """Step ``sim`` to ``end_ns``, checking each step's command against ``ref``'s."""
    n = 0
    while sim.t_ns + sim.dt_ns <= end_ns:
        want = ref.command(sim.t_ns * 1e-9, sim.truth.copy(), sim.dt)
        sim.step()
        got = sim.cmd
        assert got.swa == want.swa, (sim.t_ns, got.swa, want.swa)
        for a, b in ((got.delta, want.delta), (got.drive, want.drive), (got.brake, want.brake)):
            assert a.tobytes() == b.tobytes(), (sim.t_ns, a, b)
        n += 1
    return n


@pytest.mark.parametrize(("scenario", "model"), list(_cases()))
def test_each_steps_command_is_the_former_pythons(scenario, model):
    sim = Simulation(scenario, model)
    ref = ReferenceControl(sim)
    assert _commands_equal(sim, ref, min(CAP_NS, sim.duration_ns)) > 1000
    d = ref.driver  # and the driver's own state after it
    assert (sim.driver.swa, sim.driver.drive, sim.driver.pedal) == (d.swa, d.drive, d.pedal)


def test_open_loop_pedals_and_a_late_first_segment():
    sc = scenarios.load("accel_then_brake")  # pedal segments; then a speed segment late
    segs = (*sc.longitudinal, LongitudinalSegment(6.0, "speed", speed=12.0))
    sim = Simulation(dataclasses.replace(sc, longitudinal=segs), "twotrack")
    ref = ReferenceControl(sim)
    assert _commands_equal(sim, ref, sim.duration_ns) == sim.duration_ns // sim.dt_ns


def _pair(model: str, scenario: str, sensors: str, attach: bool):
    """Two plants with a suite each: one batched, one forced step by step (a 2nd listener)."""
    out = []
    for forced in (False, True):
        sim = Simulation(scenario, model, seed=4)
        suite = SensorSuite(PRESETS[sensors](), seed=4)
        if attach:
            suite.attach(sim)
        else:
            sim.add_step_listener(suite.on_plant_step)
        if forced:
            sim.add_step_listener(lambda tr, t_ns: None)
        assert (fused_runner(sim) is None) == forced
        out.append((sim, suite))
    return out


def _state(sim: Simulation, suite: SensorSuite) -> bytes:
    a = suite.abs
    parts = [sim.truth, sim.driver.state, sim.actuators.state, sim.cmd.delta, sim.cmd.drive,
             sim.cmd.brake, suite.truth, suite.t_step, a.phi, a.omega_prev, a.j_next, a.ring,
             a.head, a.count, a.t_last, np.array([sim.t_ns, sim.cmd.swa])]  # fmt: skip
    return b"".join(np.ascontiguousarray(p).tobytes() for p in parts)


@pytest.mark.parametrize(
    ("model", "scenario", "sensors", "attach"),
    [
        ("mb", "paper_braking_in_turn", "realistic", True),
        ("mb", "sine_with_dwell", "offsets", False),
        ("twotrack", "double_lane_change", "ideal", True),
    ],
)
def test_batches_are_the_steps_one_by_one(model, scenario, sensors, attach):
    (fast, fs), (slow, ss) = _pair(model, scenario, sensors, attach)
    for t_ns in (1_000_000, 10_500_000, 20_000_000, 777_000_000, 2_000_000_000):
        fast.advance_to(t_ns)
        slow.advance_to(t_ns)
        assert _state(fast, fs) == _state(slow, ss), t_ns
        np.testing.assert_array_equal(fs.sample(t_ns), ss.sample(t_ns))


def _standstill():
    sc = scenarios.load("accel_then_brake")
    segs = (LongitudinalSegment(0.0, "speed", speed=6.0),
            LongitudinalSegment(0.5, "pedal", brake_force=400.0))  # fmt: skip
    return dataclasses.replace(sc, initial_speed=6.0, longitudinal=segs)


def test_a_refused_step_raises_the_models_own_error_and_leaves_its_state():
    errors, states = [], []
    for forced in (False, True):
        sim = Simulation(_standstill(), "mb")
        suite = SensorSuite(seed=1)
        suite.attach(sim)
        if forced:
            sim.add_step_listener(lambda tr, t_ns: None)
        with pytest.raises(ModelRangeError) as exc:
            sim.advance_to(sim.duration_ns)
        errors.append(str(exc.value))
        states.append(_state(sim, suite) + sim.model.x.tobytes() + sim.model._f0.tobytes())
    assert errors[0] == errors[1] and "standstill" in errors[0]
    assert states[0] == states[1]


def test_what_runs_batched():
    sim = Simulation("step_steer", "mb")
    assert fused_runner(sim) is not None  # no listener
    suite = SensorSuite()
    suite.attach(sim)
    assert fused_runner(sim) is not None  # one suite
    SensorSuite().attach(sim)
    assert fused_runner(sim) is None  # two suites: step by step
    assert fused_runner(Simulation("step_steer", "mb_cr")) is None  # the package's model
    sim = Simulation("step_steer", "twotrack")
    sim.model.step = sim.model.step  # an instance's own step (a spy): step by step
    assert fused_runner(sim) is None


def _random_state(rng, sim):
    tr = sim.truth.copy()
    tr[T.VX] = rng.uniform(3.0, 40.0)
    tr[T.YAW_RATE] = rng.normal(0.0, 0.3)
    tr[T.OMEGA : T.OMEGA + 4] = rng.uniform(0.0, 150.0, 4)
    ds = sim.driver.state.copy()
    ds[[0, 1, 2, 4, 5]] = rng.normal(0.0, [0.5, 300.0, 100.0, 2.0, 0.1])
    ast = rng.normal(0.0, [0.5, 100.0, 300.0])
    return tr, ds, ast


@pytest.mark.parametrize("scenario", scenarios.names())
def test_kernels_run_as_python_with_the_same_numbers(scenario):
    rng = np.random.default_rng(7)
    sim = Simulation(scenario, "twotrack")
    d, a = sim.driver, sim.actuators
    for _ in range(200):
        t = rng.uniform(-0.5, sim.scenario.duration + 1.0)
        tr, ds, ast = _random_state(rng, sim)
        outs = []
        for fn in (control_step, control_step.py_func):
            ds1, ast1, cmd = ds.copy(), ast.copy(), np.zeros((3, 4))
            swa = fn(t, tr, 1e-3, d.dp, d.seg, d.pts, ds1, sim.w_front, sim.w_rear, a.ap, ast1,
                     cmd[0], cmd[1], cmd[2])  # fmt: skip
            outs.append((swa, ds1.tobytes(), ast1.tobytes(), cmd.tobytes()))
        assert outs[0] == outs[1], t
        for fn in (driver_update, driver_update.py_func):
            ds1 = ds.copy()
            fn(d.dp, d.seg, d.pts, ds1, t, tr, 1e-3)
            outs.append(ds1.tobytes())
        assert outs[2] == outs[3]
        args = (rng.normal(0, 2.0), rng.uniform(-100, 5000), rng.uniform(-100, 1500),
                rng.uniform(0, 200))  # fmt: skip
        res = []
        for fn in (actuator_update, actuator_update.py_func):
            ast1, cmd = ast.copy(), np.zeros((3, 4))
            fn(a.ap, ast1, *args, cmd[0], cmd[1], cmd[2])
            res.append(ast1.tobytes() + cmd.tobytes())
        assert res[0] == res[1]
        if d.pts.shape[0]:
            assert interp_table(d.pts, t) == interp_table.py_func(d.pts, t)
        assert sine_dwell(d.dp, t) == sine_dwell.py_func(d.dp, t)
