"""The extended mode's longitudinal channel: slips from w^, own relaxation, ax force balance.

On the BO oracle (``conftest``), with the extended load model set to eq. 16's so that only the
longitudinal additions differ from the paper mode.
"""

from __future__ import annotations

import numpy as np

from ecu.observer import MODE_EXTENDED, MODE_PAPER, load_params, new_input, new_state
from ecu.observer import params as P
from ecu.observer import slots as S
from ecu.observer.model import tilt_compensated, tilt_compensated_lagged

MS = 1000  # samples per second (1 ms steps)
FRAME = 10  # [samples] one 100 Hz frame: a measurement is held for 10 steps


def _eq16_loads(p: np.ndarray) -> np.ndarray:
    p = p.copy()
    p[P.P_LOAD_TAU] = 0.0
    p[P.P_ROLL_SHARE_F] = p[P.P_LR] / (p[P.P_LF] + p[P.P_LR])
    p[P.P_EXT_H] = p[P.P_H]
    p[P.P_ROLL_GRAD] = p[P.P_PITCH_GRAD] = 0.0
    return p


def _with_inputs(bo: dict, u: np.ndarray) -> dict:
    return {**bo, "u": u}


def test_shipped_and_default_parameters():
    v = load_params("cr_vehicle2")
    assert v.ext_sigma_x == (1.0,) * 4 and v.ext_gain_fx == 100.0
    assert v.ax_offset_tau == 1.0 and v.ext_gain_vx == 0.5
    p = v.to_array()
    assert np.all(p[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] == 1.0)
    assert p[P.P_EXT_K_FX] == 100.0 and p[P.P_EXT_AX_TAU] == 1.0 and p[P.P_EXT_K_VX] == 0.5
    # Not set: the paper's relaxation lengths, no force balance, no offset, no blend.
    q = load_params("peugeot406")
    assert q.ext_sigma_x == q.sigma_x and q.ext_gain_fx == 0.0
    assert q.ax_offset_tau == 0.0 and q.ext_gain_vx == 0.0
    # Slots are only appended (numba caches of other modules hold the old numbers).
    assert (P.P_EXT_K_FX, P.P_EXT_SIGX, P.P_EXT_AX_TAU, P.P_EXT_K_VX, P.N_P) == (64, 65, 69, 70, 71)


def test_lagged_tilt_compensation_settles_to_the_quasi_static_one(p_cr2):
    x, u = new_state(), new_input()
    u[S.AX], u[S.AY] = -5.0, 4.0
    ax_q, ay_q = tilt_compensated(u, p_cr2)
    x[S.AXF], x[S.AYF] = ax_q, ay_q  # settled: the lag's state holds the kinematic values
    ax_l, ay_l = tilt_compensated_lagged(x, 0, u, p_cr2)
    assert abs(ax_l - ax_q) < 1e-12 and abs(ay_l - ay_q) < 1e-12
    # Just after a step the body has not pitched yet: the reading is taken as it is.
    x[S.AXF] = x[S.AYF] = 0.0
    assert tilt_compensated_lagged(x, 0, u, p_cr2) == (-5.0, 4.0)


def test_paper_mode_ignores_the_extended_parameters(bo, p_cr2, run_obs):
    q = p_cr2.copy()
    q[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] = 3.0
    q[P.P_EXT_K_FX] = 500.0
    q[P.P_EXT_AX_TAU] = 0.1
    a = run_obs(bo, p_cr2, MODE_PAPER, vx_err=1.0)
    b = run_obs(bo, q, MODE_PAPER, vx_err=1.0)
    np.testing.assert_array_equal(a["x"], b["x"])
    np.testing.assert_array_equal(a["y"], b["y"])


def test_wheel_speed_ripple_is_filtered(bo, p_cr2, run_obs):
    """0.09 rad/s RMS of frame-held noise on the wheel speeds (the ABS ripple of the realistic
    sensors): the extended mode's F^x error is less than half the paper mode's."""
    rng = np.random.default_rng(1)
    u = bo["u"].copy()
    n = u.shape[0]
    noise = np.repeat(rng.standard_normal((n // FRAME + 1, 4)) * 0.09, FRAME, axis=0)[:n]
    u[:, S.OMEGA : S.OMEGA + 4] += noise
    data = _with_inputs(bo, u)
    p = _eq16_loads(p_cr2)
    late = slice(MS, None)
    rms = {}
    for mode in (MODE_PAPER, MODE_EXTENDED):
        est = run_obs(data, p, mode)
        assert np.all(np.isfinite(est["x"]))
        err = est["x"][late, S.FX : S.FX + 4] - bo["x"][late, S.FX : S.FX + 4]
        rms[mode] = float(np.sqrt(np.mean(err**2)))
    assert rms[MODE_EXTENDED] < 0.5 * rms[MODE_PAPER], rms


def test_accelerometer_offset_is_estimated(bo, p_cr2, run_obs):
    """A constant 0.2 m/s^2 accelerometer offset ends in b_ax, not in Vx^ or F^x."""
    u = bo["u"].copy()
    u[:, S.AX] += 0.2
    p = _eq16_loads(p_cr2)
    est = run_obs(_with_inputs(bo, u), p, MODE_EXTENDED)
    steady = slice(3 * MS, 4 * MS)  # 3 tau_b after the start, before the brake ramp
    assert np.abs(est["x"][steady, S.BAX] - 0.2).max() < 0.02
    assert np.abs(est["x"][steady, S.VX] - bo["x"][steady, S.VX]).max() < 0.01
    err = est["x"][steady, S.FX : S.FX + 4] - bo["x"][steady, S.FX : S.FX + 4]
    assert np.abs(err).max() < 30.0  # [N] (0.2 m/s^2 M = 220 N uncorrected)
    # Without the offset estimate the bias balances against the slips: a Vx^ offset of about
    # (sigma k_fx / v) M b v / (4 C_s) ~ 0.08 m/s.
    p[P.P_EXT_AX_TAU] = 0.0
    est = run_obs(_with_inputs(bo, u), p, MODE_EXTENDED)
    err0 = np.abs(est["x"][steady, S.VX] - bo["x"][steady, S.VX]).max()
    assert err0 > 0.04
