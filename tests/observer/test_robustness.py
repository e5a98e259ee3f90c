"""Guards: standstill, low speed, tiny or bad dt, huge or non-finite inputs: never NaN or inf."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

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
    open_loop_step,
)
from vecu.ecu.observer import slots as S

P = load_params("cr_vehicle2").to_array()
P_RK4 = P.copy()
P_RK4[13] = 1.0  # P_INTEGRATOR


def _finite(*arrays: np.ndarray) -> bool:
    return all(bool(np.all(np.isfinite(a))) for a in arrays)


def test_standstill_freezes_torque_and_flags_it():
    for mode in (MODE_PAPER, MODE_EXTENDED):
        x, u, y = new_state(), new_input(), new_output()
        observer_init(x, P, 0.0)
        x[S.T : S.T + 4] = [12.0, -5.0, 3.0, 0.0]  # whatever T^ was when the car stopped
        rng = np.random.default_rng(1)
        for _ in range(200):
            u[S.OMEGA : S.OMEGA + 4] = rng.normal(0.0, 0.05, 4)  # sensor noise at standstill
            observer_substeps(x, u, P, 1e-3, 10, mode, y)
            assert _finite(x, y)
        np.testing.assert_array_equal(x[S.T : S.T + 4], [12.0, -5.0, 3.0, 0.0])
        assert np.all(y[S.QUALITY : S.QUALITY + 4] == S.Q_NOT_OBSERVABLE)
        assert y[S.CONVERGED] == 0.0
        assert abs(x[S.VX]) < 0.5


def test_very_low_speed_rolling_is_finite_and_flagged():
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, P, 0.3)
    u[S.OMEGA : S.OMEGA + 4] = 0.3 / 0.344
    for _ in range(2000):
        observer_step(x, u, P, 1e-3, MODE_PAPER, y)
    assert _finite(x, y)
    assert np.all(y[S.QUALITY : S.QUALITY + 4] == S.Q_NOT_OBSERVABLE)
    assert abs(x[S.VX] - 0.3) < 0.05


def test_tiny_zero_negative_and_bad_dt():
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, P, 20.0)
    u[S.OMEGA : S.OMEGA + 4] = 20.0 / 0.344
    before = x.copy()
    for dt in (0.0, -1e-3, math.nan, math.inf, -math.inf):
        observer_step(x, u, P, dt, MODE_PAPER, y)
        np.testing.assert_array_equal(x[: S.N_ODE], before[: S.N_ODE])
        assert _finite(x, y)
    for dt in (1e-300, 1e-12, 1e-9, 0.5, 10.0):
        observer_step(x, u, P, dt, MODE_PAPER, y)
        assert _finite(x, y)


def test_huge_wheel_speeds_and_non_finite_inputs():
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, P, 20.0)
    u[S.OMEGA : S.OMEGA + 4] = [1e6, -1e300, 1e308, 0.0]
    u[S.AX], u[S.AY] = 1e300, -1e300
    observer_substeps(x, u, P, 1e-3, 1000, MODE_EXTENDED, y)
    assert _finite(x, y)
    u[:] = [math.nan, math.inf, -math.inf, 1.0, math.nan, 0.0, 0.0, 0.0, math.nan, math.inf, 1.0]
    observer_substeps(x, u, P, 1e-3, 100, MODE_PAPER, y)
    assert _finite(x, y, u)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(finite, min_size=S.N_U, max_size=S.N_U),
    st.lists(finite, min_size=4, max_size=4),
    st.floats(min_value=-50.0, max_value=80.0),
    st.sampled_from([1e-6, 1e-3, 1e-2, 0.1]),
    st.integers(min_value=0, max_value=3),
)
def test_any_finite_input_gives_finite_output(uvals, torque, vx0, dt, variant):
    """Observer (both modes, Euler and RK4) and the open-loop model, arbitrary finite inputs."""
    p = P_RK4 if variant % 2 else P
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, p, vx0)
    u[:] = uvals
    if variant < 2:
        observer_substeps(x, u, p, dt, 20, variant % 2, y)
    else:
        tq = np.array(torque)
        for _ in range(20):
            open_loop_step(x, tq, u, p, dt, y)
    assert _finite(x, y)
