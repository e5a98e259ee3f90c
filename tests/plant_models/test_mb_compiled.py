"""The compiled multi-body model ("mb") is the CommonRoad package's model ("mb_cr"), number for
number: its right-hand side against ``vehicle_dynamics_mb`` on random states, whole scenario runs
of both paths against each other, and the same range errors.

Tolerances. Derivative: per component ``1e-9`` relative to the larger of the value and the
component's magnitude over the sample. Whole runs: ``tools.bench.plant_bench.TRUTH_TOLERANCES``
(Vx, Vy 1e-6 m/s, yaw rate 1e-6 rad/s, forces 1e-3 N, ...) on every plant step. Both paths
evaluate the same floating-point expressions, so in practice they agree bit for bit; the
tolerances are what the plant promises. The runs here are capped at ``CAP`` s per scenario and
vehicle (the paper's scenario on vehicle 2 runs whole); ``python -m vecu.tools.bench.plant_bench
--crosscheck`` runs every scenario whole on vehicles 1-3.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import tracemalloc

import numpy as np
import pytest
from numba.core.runtime import _nrt_python, rtsys
from vehiclemodels.init_mb import init_mb
from vehiclemodels.utils.steering_constraints import steering_constraints
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from vecu.common.errors import ConfigError
from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.models import make_model
from vecu.plant.models import mb_eqs as E
from vecu.plant.models import mb_params as P
from vecu.plant.models.base import Command, ModelRangeError
from vecu.plant.models.mb_compiled import CompiledMultibodyModel, initial_state, steering_rate
from vecu.plant.models.mb_tires import tire_forces as package_tire_forces
from vecu.plant.models.multibody import MultibodyModel, mb_parameters
from vecu.plant.simulator import Simulation
from vecu.plant.variation import Variation
from vecu.tools.bench.plant_bench import TRUTH_TOLERANCES, record_truth, truth_deviation

VEHICLES = (1, 2, 3)
CAP = 6.0  # [s] simulated per scenario and vehicle here (the bench runs them whole)
RTOL = 1e-9  # derivative, relative to max(|value|, the component's magnitude)


def _settled(vehicle: int) -> np.ndarray:
    m = CompiledMultibodyModel(vehicle, 0.01)
    m.reset(20.0)
    return m.x.copy()


def _random_states(vehicle: int, n: int, rng, kinematic: bool = False) -> np.ndarray:
    """States near the operating range: the settled car with every motion varied."""
    p = mb_parameters(vehicle)
    base = _settled(vehicle)
    xs = np.tile(base, (n, 1))
    u = lambda lo, hi: rng.uniform(lo, hi, n)  # noqa: E731
    xs[:, E.VX] = u(-0.09, 0.09) if kinematic else u(2.0, 45.0)
    xs[:, E.VY] = u(-2.0, 2.0)
    xs[:, E.YAW] = u(-4.0, 4.0)
    xs[:, E.YAW_RATE] = u(-0.8, 0.8)
    xs[:, E.DELTA] = u(-0.3, 0.3)
    xs[:, E.ROLL] += u(-0.08, 0.08)
    xs[:, E.ROLL_RATE] = u(-0.5, 0.5)
    xs[:, E.PITCH] += u(-0.04, 0.04)
    xs[:, E.PITCH_RATE] = u(-0.3, 0.3)
    xs[:, E.Z] += u(-0.03, 0.03)
    xs[:, E.VZ] = u(-0.3, 0.3)
    for axle, lever in enumerate((p.a, -p.b)):
        b = E.UNSPRUNG + E.N_U * axle
        xs[:, b + E.U_ROLL] += u(-0.01, 0.01)
        xs[:, b + E.U_ROLL_RATE] = u(-0.5, 0.5)
        xs[:, b + E.U_VY] = xs[:, E.VY] + lever * xs[:, E.YAW_RATE] + u(-0.2, 0.2)
        xs[:, b + E.U_Z] += u(-0.005, 0.005)
        xs[:, b + E.U_VZ] = u(-0.3, 0.3)
    for k in range(4):  # longitudinal slips up to +-30 %
        xs[:, E.OMEGA + k] = np.abs(xs[:, E.VX]) / p.R_w * (1.0 + u(-0.3, 0.3))
    xs[:, E.DY_F] = u(-2e-3, 2e-3)
    xs[:, E.DY_R] = u(-2e-3, 2e-3)
    return xs


def _both(x: np.ndarray, p, pv) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """(f compiled, f package, x after compiled, x after package, compiled ok)."""
    xc, xp = x.copy(), [float(v) for v in x]
    w, f = np.zeros(E.N_W), np.zeros(E.N_X)
    ok = E.deriv(xc, pv, w, f)
    ref = np.array(vehicle_dynamics_mb(xp, (0.0, 0.0), p), dtype=float)
    return f, ref, xc, np.array(xp), ok


def _assert_close(f: np.ndarray, ref: np.ndarray) -> None:
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-12)  # per component, over the sample
    bad = np.abs(f - ref) > RTOL * np.maximum(np.abs(ref), scale)
    assert not bad.any(), [
        (int(i), int(j), float(f[i, j]), float(ref[i, j])) for i, j in np.argwhere(bad)[:5]
    ]


# ---- (a) the right-hand side against the package -----------------------------------------------
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_derivative_matches_the_package(vehicle):
    p = mb_parameters(vehicle)
    pv = P.pack_mb_params(p)
    rng = np.random.default_rng(vehicle)
    xs = np.vstack([_random_states(vehicle, 400, rng), _random_states(vehicle, 20, rng, True)])
    fs, refs = np.empty_like(xs), np.empty_like(xs)
    for i, x in enumerate(xs):
        fs[i], refs[i], _, _, ok = _both(x, p, pv)
        assert ok
    _assert_close(fs, refs)
    # the kernels run as plain Python too (the debugging path), with the same numbers
    x = xs[0].copy()
    w, f = np.zeros(E.N_W), np.zeros(E.N_X)
    E.deriv.py_func(x, pv, w, f)
    _assert_close(f[None, :], refs[:1])


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_negative_wheel_spin_is_clamped_as_in_the_package(vehicle):
    p = mb_parameters(vehicle)
    pv = P.pack_mb_params(p)
    rng = np.random.default_rng(10 + vehicle)
    xs = _random_states(vehicle, 40, rng)
    xs[np.arange(40), E.OMEGA + np.arange(40) % 4] *= -0.2  # one wheel spinning backwards
    fs, refs = np.empty_like(xs), np.empty_like(xs)
    for i, x in enumerate(xs):
        fs[i], refs[i], x_c, x_p, _ = _both(x, p, pv)
        assert np.array_equal(x_c, x_p)  # the state clamped in place, as the package does
        assert fs[i, E.OMEGA + i % 4] == 0.0
    _assert_close(fs, refs)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_tire_forces_match_the_package_paths_truth(vehicle):
    p = mb_parameters(vehicle)
    pv = P.pack_mb_params(p)
    rng = np.random.default_rng(20 + vehicle)
    w = np.zeros(E.N_W)
    fx, fy, fz = np.zeros(4), np.zeros(4), np.zeros(4)
    for x in _random_states(vehicle, 100, rng):
        assert E.tire_forces(x, pv, w)
        package_tire_forces(x.tolist(), p, fx, fy, fz)
        for got, want in ((E.W_FX, fx), (E.W_FY, fy), (E.W_FZ, fz)):
            np.testing.assert_allclose(w[got : got + 4], want, rtol=RTOL, atol=1e-9)


def test_a_zero_wheel_speed_is_flagged_where_the_package_divides_by_zero():
    p = mb_parameters(2)
    pv = P.pack_mb_params(p)
    x = _settled(2)
    x[E.YAW_RATE] = 2.0
    x[E.VX] = 0.5 * p.T_r * 2.0  # the rear right wheel centre stands still
    x[E.VY] = 0.0
    with pytest.raises(ZeroDivisionError):
        vehicle_dynamics_mb(x.tolist(), (0.0, 0.0), p)
    assert not E.deriv(x.copy(), pv, np.zeros(E.N_W), np.zeros(E.N_X))
    x[E.YAW_RATE] = 0.5
    assert E.deriv(x.copy(), pv, np.zeros(E.N_W), np.zeros(E.N_X))


def test_parameters_are_the_package_objects_including_a_variation():
    p = mb_parameters(3)
    v = P.pack_mb_params(p)
    assert v[P.P_M] == p.m and v[P.P_R_W] == p.R_w and v[P.P_LEVER + 1] == -p.b
    assert v[P.P_PKY1] == p.tire.p_ky1 and v[P.P_STEER_V_MAX] == p.steering.v_max
    var = Variation(mass=1.2, friction=0.8)
    m = CompiledMultibodyModel(3, 0.0, var)
    assert m.params[P.P_M_S] == pytest.approx(1.2 * p.m_s)
    assert m.params[P.P_PDY1] == pytest.approx(0.8 * p.tire.p_dy1)
    assert mb_parameters(3).m_s == p.m_s  # the package's object is left alone


def test_initial_state_is_the_packages():
    for vehicle in VEHICLES:
        p = mb_parameters(vehicle)
        x = np.zeros(E.N_X)
        initial_state(17.5, 0.4, p, x)
        assert np.array_equal(x, np.array(init_mb([0.0, 0.0, 0.0, 17.5, -0.4, 0.0, 0.0], p)))


# ---- (b) whole runs of both paths ---------------------------------------------------------------
def _cases():
    for vehicle in VEHICLES:
        for name in scenarios.names():
            full = name == scenarios.DEFAULT and vehicle == 2
            yield pytest.param(name, vehicle, None if full else CAP, id=f"{name}-v{vehicle}")


@pytest.mark.parametrize(("scenario", "vehicle", "duration"), list(_cases()))
def test_whole_runs_match_the_package(scenario, vehicle, duration):
    fast, err_fast = record_truth(scenario, "mb", vehicle, duration)
    ref, err_ref = record_truth(scenario, "mb_cr", vehicle, duration)
    assert err_fast == err_ref is None
    assert len(fast) > 1000 and fast.shape == ref.shape
    dev = truth_deviation(fast, ref)
    over = {q: d for q, d in dev.items() if not d <= TRUTH_TOLERANCES[q]}
    assert not over, over
    if duration is None:  # the same expressions on the same libm: the same bits
        assert np.array_equal(fast, ref)


def test_steering_limits_are_the_packages():
    st = mb_parameters(2).steering
    pv = P.pack_mb_params(mb_parameters(2))
    for delta in (-1.2, st.min, -0.5, 0.0, 0.5, st.max, 1.2):
        for v in (-3.0, st.v_min, -0.1, 0.0, 0.1, st.v_max, 3.0):
            assert steering_rate(delta, v, pv) == steering_constraints(delta, v, st), (delta, v)


def test_a_steering_step_is_rate_limited_as_in_the_package():
    truths = {}
    for model in (CompiledMultibodyModel(2, 0.01), MultibodyModel(2, 0.01)):
        model.reset(15.0)
        cmd = Command()
        cmd.delta[:2] = 0.1  # [rad] at once: the package's 0.4 rad/s reaches it in 0.25 s
        rows = []
        for _ in range(500):
            model.step(1e-3, cmd)
            rows.append(model.truth.copy())
        truths[model.name] = np.array(rows)
    fast = truths["mb"]
    assert fast[99, T.DELTA] == pytest.approx(0.4 * 0.1, rel=1e-9)  # 100 steps at the rate limit
    dev = truth_deviation(fast, truths["mb_cr"])
    assert all(dev[q] <= tol for q, tol in TRUTH_TOLERANCES.items()), dev


def test_a_varied_car_matches_the_package():
    var = Variation(mass=1.1, cg_height=1.05, friction=0.9, tire_stiffness=1.1)
    rows = {}
    for model in ("mb", "mb_cr"):
        sim = Simulation("paper_braking_in_turn", model, variation=var)
        out = [sim.truth.copy()]
        for _ in range(1500):
            sim.step()
            out.append(sim.truth.copy())
        rows[model] = np.array(out)
    dev = truth_deviation(rows["mb"], rows["mb_cr"])
    assert all(dev[q] <= tol for q, tol in TRUTH_TOLERANCES.items()), dev


# ---- (c) the range errors ------------------------------------------------------------------------
def _brake_to_standstill(model) -> tuple[int, str, np.ndarray]:
    model.reset(4.0)
    cmd = Command()
    cmd.brake[:] = 3000.0  # locks every wheel, the car stops within a second
    rows = []
    for i in range(3000):
        try:
            model.step(1e-3, cmd)
        except ModelRangeError as exc:
            return i, str(exc), np.array(rows)
        rows.append(model.truth.copy())
    raise AssertionError("the car did not stop")


def test_standstill_is_the_same_sentence_at_the_same_step():
    fast = _brake_to_standstill(CompiledMultibodyModel(2))
    ref = _brake_to_standstill(MultibodyModel(2))
    assert fast[:2] == ref[:2]
    assert "cannot simulate standstill" in fast[1] and "end the scenario" in fast[1]
    assert (fast[2][:, T.OMEGA : T.OMEGA + 4] == 0.0).any()  # locked wheels: spin clamped at 0
    dev = truth_deviation(fast[2], ref[2])  # the truth of the locked wheels is the package's too
    assert all(dev[q] <= tol for q, tol in TRUTH_TOLERANCES.items()), dev


@pytest.mark.slow
def test_a_spin_is_the_same_error_at_the_same_time():
    sc = scenarios.load("sine_with_dwell")
    too_much = dataclasses.replace(sc, lateral=dataclasses.replace(sc.lateral, amplitude=70.0))
    seen = {}
    for model in ("mb", "mb_cr"):
        sim = Simulation(too_much, model)
        with pytest.raises(ModelRangeError) as info:
            sim.advance_to(sim.duration_ns)
        seen[model] = (sim.t_ns, str(info.value))
    (t_fast, msg_fast), (t_ref, msg_ref) = seen["mb"], seen["mb_cr"]
    assert t_fast == t_ref
    assert "car spun or stopped (a wheel-frame speed reached zero)" in msg_fast
    assert msg_fast.split(": a wheel")[0] == msg_ref.split(": a wheel")[0]  # the same vx


def test_a_state_that_is_not_finite_is_a_clear_error():
    m = CompiledMultibodyModel(2)
    m.reset(20.0)
    x_before = m.x.copy()
    m.x[E.PITCH_RATE] = math.nan
    x_before[E.PITCH_RATE] = math.nan
    with pytest.raises(ModelRangeError, match=r"car spun or stopped \(the state is no longer fin"):
        m.step(1e-3, Command())
    assert np.array_equal(m.x, x_before, equal_nan=True)  # a failed step changes nothing


# ---- the model behind make_model -----------------------------------------------------------------
def test_make_model_names_both_paths():
    fast, ref = make_model("mb", 2, 0.01), make_model("mb_cr", 2, 0.01)
    assert isinstance(fast, CompiledMultibodyModel) and fast.name == "mb"
    assert isinstance(ref, MultibodyModel) and ref.name == "mb_cr"
    for attr in ("mass", "radius", "wheel_inertia", "wheelbase"):
        assert getattr(fast, attr) == getattr(ref, attr)
    with pytest.raises(ConfigError, match="mb, twotrack, mb_cr"):
        make_model("mb_fast", 2, 0.0)


def _nrt() -> tuple[int, int]:
    """(allocator calls so far, allocations still alive) of numba's runtime."""
    _nrt_python.memsys_enable_stats()
    st = rtsys.get_allocation_stats()
    return st.alloc + st.mi_alloc, (st.alloc - st.free) + (st.mi_alloc - st.mi_free)


def test_the_plant_step_does_not_allocate():
    model = CompiledMultibodyModel(2, 0.01)
    model.reset(20.0)
    cmd = Command()
    cmd.delta[:2] = 0.02
    cmd.drive[:] = 20.0
    model.step(1e-3, cmd)
    gc.collect()
    gc.disable()
    try:
        tracemalloc.start()
        model.step(1e-3, cmd)
        nrt0 = _nrt()
        traced0, _ = tracemalloc.get_traced_memory()
        for _ in range(5000):
            model.step(1e-3, cmd)
        traced1, _ = tracemalloc.get_traced_memory()
        nrt1 = _nrt()
        tracemalloc.stop()
    finally:
        gc.enable()
    # only the call boundary touches numba's allocator: it wraps each of the step kernel's 10
    # array arguments (2 calls each); nothing inside the step allocates
    assert nrt1[1] == nrt0[1], "numba memory left allocated"
    assert (nrt1[0] - nrt0[0]) / 5000 <= 2 * 10
    assert traced1 - traced0 <= 2048
