"""The ekf mode's filter (ecu.observer.ekf) in isolation: allocation, gating, learning, guards."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit
from numba.core.runtime import _nrt_python, rtsys

from vecu.common.errors import ConfigError
from vecu.ecu.observer import MODE_EKF, load_params, new_input, new_output, new_state
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf import ekf_cycle
from vecu.ecu.observer.ekf_params import N_LOAD, P_K_LOADS, P_K_RRA
from vecu.ecu.observer.ekf_slots import A_LEARN_T, A_RESETS, KBR, KT, KVX, KW, XAUX, XK, XP
from vecu.ecu.observer.params import params_from_dict
from vecu.ecu.observer.uio import steering_to_road_wheel
from vecu.ecu.runtime.ecu import ObserverEcu

R = 0.344  # [m] rolling radius of cr_vehicle2


def _setup(v: float = 20.0, swa: float = 0.0, ay: float = 0.0, r: float = 0.0, bias=0.0):
    p = load_params("cr_vehicle2").to_array()
    x, u, y = new_state(), new_input(), new_output()
    u[S.OMEGA : S.OMEGA + 4] = v / R
    u[S.AY], u[S.YAW_RATE] = ay, r + bias
    steering_to_road_wheel(swa, p, u)
    return p, x, u, y


def _nrt() -> int:
    _nrt_python.memsys_enable_stats()
    st = rtsys.get_allocation_stats()
    return st.alloc + st.mi_alloc


@njit
def _cycles(x, u, p, y, n):
    for _ in range(n):
        ekf_cycle(x, u, p, y, False)


def test_a_cycle_allocates_nothing():
    p, x, u, y = _setup()
    _cycles(x, u, p, y, 2)  # compile
    a = _nrt()
    _cycles(x, u, p, y, 1)
    b = _nrt()
    _cycles(x, u, p, y, 500)
    c = _nrt()
    # only the call boundary wraps the four arrays; 500 cycles cost what one costs
    assert c - b == b - a
    assert np.all(np.isfinite(x))


def test_straight_steady_driving_learns_the_gyro_offset_and_a_turn_does_not():
    p, x, u, y = _setup(bias=0.004)  # 0.23 deg/s
    for _ in range(150):
        ekf_cycle(x, u, p, y, False)
    assert y[S.OFS_LEARNT] == 1.0
    assert x[XK + KBR] == pytest.approx(0.004, abs=4e-4)
    learnt, t_learn = x[XK + KBR], x[XAUX + A_LEARN_T]
    # a steady left turn: 30 deg on the wheel, ay 3 m/s^2, and a gyro that reads 0.01 high
    steering_to_road_wheel(math.radians(30.0), p, u)
    u[S.AY], u[S.YAW_RATE] = 3.0, 0.15 + 0.014
    for _ in range(100):
        ekf_cycle(x, u, p, y, False)
    assert x[XK + KBR] == learnt  # Schmidt: consider state outside learning, not corrected
    assert x[XAUX + A_LEARN_T] == t_learn


def test_each_wheel_torque_carries_the_rolling_resistance_of_its_load():
    # a wheel's rolling resistance (-f_rr R Fz, estimator.rolling_resistance_arm) moves with
    # its own load, which the brake and drive patterns cannot part: a load transfer moves each
    # torque by it before any measurement (coasting cycles: predictions only)
    p, x, u, y = _setup(v=15.0)
    arm = p[P_K_RRA]
    assert arm > 0.003  # identified on cr_vehicle2 (f_rr 0.01, R 0.344 m)
    _cycles(x, u, p, y, 100)
    u[S.AY] = 4.0  # the loads go to the right wheels
    ekf_cycle(x, u, p, y, True)  # sends the loads of the next instant
    fz0 = y[S.FZ : S.FZ + 4].copy()
    t0 = x[XK + KT : XK + KT + 4].copy()
    ekf_cycle(x, u, p, y, True)  # (its step 1 takes the torques to them)
    moved = x[XK + KT : XK + KT + 4] - t0
    assert fz0[1] - fz0[0] > 300.0 and fz0[3] - fz0[2] > 300.0
    for k in range(4):
        # what the loads sent before this pair of cycles were: the static ones (ay = 0)
        fz_before = p[P_K_LOADS + N_LOAD * k]
        assert moved[k] == pytest.approx(-arm * (fz0[k] - fz_before), abs=0.05)


def test_a_wheel_speed_spike_is_gated():
    p, x, u, y = _setup()
    for _ in range(100):
        ekf_cycle(x, u, p, y, False)
    w0 = x[XK + KW + 1]
    u[S.OMEGA + 1] += 5.0  # one sample 1.7 m/s off
    ekf_cycle(x, u, p, y, False)
    assert y[S.GATED + 1] == 1.0 and y[S.GATED] == 0.0
    assert abs(x[XK + KW + 1] - w0) < 0.1
    u[S.OMEGA + 1] -= 5.0
    ekf_cycle(x, u, p, y, False)
    assert y[S.GATED + 1] == 0.0


def test_a_lasting_change_is_taken_after_a_few_samples():
    p, x, u, y = _setup()
    for _ in range(100):
        ekf_cycle(x, u, p, y, False)
    u[S.OMEGA + 2] += 5.0  # stays: a real change (not a spike) must not be gated for ever
    gated = []
    for _ in range(10):
        ekf_cycle(x, u, p, y, False)
        gated.append(y[S.GATED + 2])
    assert sum(gated) <= 3 and gated[-1] == 0.0


def test_a_runaway_state_restarts_the_filter_and_keeps_the_offsets():
    p, x, u, y = _setup(bias=0.004)
    for _ in range(150):
        ekf_cycle(x, u, p, y, False)
    learnt = x[XK + KBR]
    x[XK + KVX] = np.nan
    ekf_cycle(x, u, p, y, False)
    assert x[XAUX + A_RESETS] == 1.0
    # kept (not back to 0); this cycle, straight again, learns on from there
    assert np.all(np.isfinite(x[XK:XP])) and x[XK + KBR] == pytest.approx(learnt, abs=1e-4)
    assert x[S.VX] == pytest.approx(20.0, abs=0.2)


def test_the_covariance_stays_symmetric_and_positive():
    p, x, u, y = _setup(swa=0.3, ay=2.0, r=0.1)
    for _ in range(300):
        ekf_cycle(x, u, p, y, False)
    P = x[XP : XP + S.NK * S.NK].reshape(S.NK, S.NK)
    assert np.allclose(P, P.T, atol=1e-9 * np.abs(P).max())
    assert np.linalg.eigvalsh(0.5 * (P + P.T)).min() > -1e-6 * np.abs(P).max()


def test_the_ekf_mode_needs_an_estimator_section():
    with pytest.raises(ConfigError, match="identify"):
        ObserverEcu(None, params="peugeot406", mode=MODE_EKF)


def test_estimator_section_errors_are_one_sentence():
    import tomllib

    from vecu.ecu.observer.params import PARAMS_DIR

    doc = tomllib.loads((PARAMS_DIR / "cr_vehicle2.toml").read_text())
    doc["estimator"]["tire"]["peak_xx"] = 1.0
    with pytest.raises(ConfigError, match="unknown key 'peak_xx'"):
        params_from_dict(doc, "x.toml")
    del doc["estimator"]["tire"]["peak_xx"]
    del doc["estimator"]["loads"]
    with pytest.raises(ConfigError, match=r"\[estimator.loads\]"):
        params_from_dict(doc, "x.toml")


def test_a_load_model_without_the_heave_terms_still_loads():
    """Files of the 9-coefficient load model (before the heave terms) read as c9 = c10 = 0;
    any other length is one sentence."""
    import tomllib

    from vecu.ecu.observer.ekf_params import N_LOAD, P_K_LOADS, P_K_SUSP
    from vecu.ecu.observer.params import PARAMS_DIR

    doc = tomllib.loads((PARAMS_DIR / "cr_vehicle2.toml").read_text())
    full = params_from_dict(doc, "x.toml").to_array()
    for w in doc["estimator"]["loads"]:
        doc["estimator"]["loads"][w] = doc["estimator"]["loads"][w][:9]
    for key in ("heave_frequency", "heave_damping"):
        del doc["estimator"]["suspension"][key]
    old = params_from_dict(doc, "x.toml").to_array()
    for k in range(4):
        row = slice(P_K_LOADS + N_LOAD * k, P_K_LOADS + N_LOAD * (k + 1))
        assert np.array_equal(old[row][:9], full[row][:9]) and not old[row][9:].any()
    assert old[P_K_SUSP + 6] == 10.0 and old[P_K_SUSP + 7] == 0.3  # the defaults
    doc["estimator"]["loads"]["FL"] = doc["estimator"]["loads"]["FL"][:8]
    with pytest.raises(ConfigError, match="list of 11 numbers"):
        params_from_dict(doc, "x.toml")


def test_each_cycle_measures_with_the_loads_the_previous_cycle_sent_for_its_instant():
    """The load model predicts one cycle ahead (tools.identify.loads.LEAD): the loads sent at
    cycle k are the estimate for cycle k + 1's instant, where its tire pseudo-measurements use
    them (not the model again on cycle k + 1's inputs); the Fy sent carries the tire model's
    change over the cycle (STEER_LEAD), so it is not the filter's state."""
    from vecu.ecu.observer.ekf_slots import A_FZ, KFY

    p, x, u, y = _setup(ay=2.0, r=0.1)
    for k in range(60):
        u[S.AY] = 2.0 + 2.0 * math.sin(0.2 * k)
        steering_to_road_wheel(0.3 + 0.2 * math.sin(0.2 * k), p, u)
        ekf_cycle(x, u, p, y, False)
        assert np.array_equal(x[XAUX + A_FZ : XAUX + A_FZ + 4], y[S.FZ : S.FZ + 4])
    assert np.abs(x[S.FY : S.FY + 4] - x[XK + KFY : XK + KFY + 4]).max() > 1.0
    # what the next cycle measures with: the loads as sent (here made 20 % higher)
    x2, y2 = x.copy(), y.copy()
    x2[XAUX + A_FZ : XAUX + A_FZ + 4] *= 1.2
    ekf_cycle(x, u, p, y, False)
    ekf_cycle(x2, u, p, y2, False)
    assert np.abs(x2[XK + KFY : XK + KFY + 4] - x[XK + KFY : XK + KFY + 4]).max() > 1.0
