"""The UIO (eq. 47/48) on data of its own model: it must recover torques and states exactly."""

from __future__ import annotations

import numpy as np

from ecu.observer import MODE_EXTENDED, MODE_PAPER
from ecu.observer import params as P
from ecu.observer import slots as S
from ecu.observer.params import P_INTEGRATOR

MS = 1000  # samples per second (1 ms steps)


def _torque_err(bo, est, sl):
    return np.abs(est["x"][sl, S.T : S.T + 4] - bo["torque"][sl])


def test_profile_is_braking_in_turn(bo):
    x = bo["x"]
    turn = slice(3 * MS, 4 * MS)
    radius = np.mean(x[turn, S.VX] / x[turn, S.R])
    assert 90.0 < radius < 110.0  # ~100 m radius
    assert abs(x[0, S.VX] - 70 / 3.6) < 1e-6
    assert x[-1, S.VX] < x[4 * MS, S.VX] - 3.0  # it brakes


def test_paper_mode_recovers_torques_and_states(bo, p_cr2, run_obs):
    est = run_obs(bo, p_cr2, MODE_PAPER)
    e = est["x"] - bo["x"]
    # Exact model, exact start: states match to numerical precision.
    assert np.abs(e[:, S.VX]).max() < 1e-6  # [m/s]
    assert np.abs(e[:, S.VY]).max() < 1e-6  # [m/s]
    assert np.abs(e[:, S.R]).max() < 1e-6  # [rad/s]
    assert np.abs(e[:, S.PSI]).max() < 1e-6  # [rad]
    assert np.abs(e[:, S.FX : S.FX + 4]).max() < 1e-3  # [N]
    assert np.abs(e[:, S.FY : S.FY + 4]).max() < 1e-3  # [N]
    # Torque: exact while constant; during the 0.2 s brake ramp (2250 N m/s on the front) the
    # double pole at -theta lags by 2 dT/dt / theta = 45 N m.
    assert _torque_err(bo, est, slice(0, 4 * MS)).max() < 1e-3  # [N m]
    assert _torque_err(bo, est, slice(4 * MS + 500, None)).max() < 1e-3
    assert _torque_err(bo, est, slice(4 * MS, 4 * MS + 500)).max() < 50.0
    assert np.all(est["y"][2 * MS :, S.QUALITY : S.QUALITY + 4] == S.Q_OK)
    conv = est["y"][:, S.CONVERGED]
    # The flag holds in steady phases; a fast torque ramp may drop it (innovation dT/dt / Iw
    # theta^2 = 0.13 rad/s on the front during the brake ramp).
    assert np.all(conv[2 * MS : 4 * MS] == 1.0)
    assert np.all(conv[5 * MS :] == 1.0)


def test_converges_from_wrong_initial_guess(bo, p_cr2, run_obs):
    """Vx off by 2 m/s, T^ = 0: converged within about 1 s (SPEC: 0.3-0.9 s)."""
    est = run_obs(bo, p_cr2, MODE_PAPER, vx_err=2.0)
    e = est["x"] - bo["x"]
    assert abs(e[0, S.VX]) > 1.9
    assert abs(e[MS // 2, S.VX]) < 0.02  # [m/s] at 0.5 s
    assert np.abs(e[MS:, S.VX]).max() < 1e-3  # [m/s] from 1 s on
    assert _torque_err(bo, est, slice(MS, 4 * MS)).max() < 1.0  # [N m] from 1 s on
    conv = est["y"][:, S.CONVERGED]
    assert conv[0] == 0.0
    first = int(np.argmax(conv > 0))
    assert 0.2 * MS < first < 1.0 * MS  # the flag rises once the innovation settled
    assert np.all(conv[first : 4 * MS] == 1.0)


def test_extended_mode_reduces_to_the_paper_on_its_own_model(bo, p_cr2, run_obs):
    """With the extended load model set to eq. 16's (no lag, static split, CG height, no tilt)
    and the BO's relaxation lengths, the extended mode recovers the BO data too: its corrections
    (yaw rate, ay, ax force balance and offset, slip from w^) vanish at the truth."""
    p = p_cr2.copy()
    p[P.P_LOAD_TAU] = 0.0
    p[P.P_ROLL_SHARE_F] = p[P.P_LR] / (p[P.P_LF] + p[P.P_LR])
    p[P.P_EXT_H] = p[P.P_H]
    p[P.P_ROLL_GRAD] = p[P.P_PITCH_GRAD] = 0.0
    p[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] = p[P.P_SIGX : P.P_SIGX + 4]  # the BO's relaxation
    est = run_obs(bo, p, MODE_EXTENDED)
    e = est["x"] - bo["x"]
    # Steady: before the brake ramp and 1.5 s after it (the ax offset estimate, tau_b = 1 s,
    # takes up the ramp's relaxation lag F_x0 - Fx and lets it go again).
    steady = np.r_[0 : 4 * MS, int(5.5 * MS) : 6 * MS]
    # Residual: the measured ay of a step is the BO's of the step before (1 ms old).
    assert np.abs(e[steady, S.VX]).max() < 2e-3
    assert np.abs(e[steady, S.VY]).max() < 2e-3
    assert np.abs(e[steady, S.R]).max() < 1e-3
    assert np.abs(e[steady, S.FX : S.FX + 4]).max() < 5.0  # [N]
    assert _torque_err(bo, est, steady).max() < 1.0
    # The 0.2 s brake ramp: the slips come from w^, which lags w while T^ lags the ramp.
    ramp = slice(4 * MS, 5 * MS)
    assert np.abs(e[ramp, S.VX]).max() < 0.05
    assert np.abs(e[ramp, S.FX : S.FX + 4]).max() < 150.0
    # From a wrong start it converges, slower than the paper mode (0.5 s): the ax force balance
    # and the Vx blend hold Vx^ to the measured acceleration while the ax offset estimate
    # (tau_b = 1 s) takes up the slips' disagreement and lets it go again.
    est = run_obs(bo, p, MODE_EXTENDED, vx_err=2.0)
    e = est["x"] - bo["x"]
    assert np.abs(e[2 * MS : 4 * MS, S.VX]).max() < 0.01
    assert _torque_err(bo, est, slice(2 * MS, 4 * MS)).max() < 6.0
    assert _torque_err(bo, est, slice(3 * MS, 4 * MS)).max() < 1.0


def test_extended_mode_uses_the_yaw_rate(bo, p_cr2, run_obs):
    """A wrong r^ start is pulled to the measured yaw rate: faster than in the paper mode.

    With the paper's relaxation lengths (the yaw channel alone). The shipped extended mode's
    1 m longitudinal relaxation slows the left/right Fx moment that also damps r^ (measured:
    about as fast as the paper mode, 0.72e-3 vs 0.66e-3 rad/s); bounded below."""
    p = p_cr2.copy()
    p[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] = p[P.P_SIGX : P.P_SIGX + 4]
    errs = {}
    for mode in (MODE_PAPER, MODE_EXTENDED):
        est = run_obs(bo, p, mode, r_err=0.05)
        errs[mode] = np.abs(est["x"][200:800, S.R] - bo["x"][200:800, S.R]).max()
    assert errs[MODE_EXTENDED] < 0.7 * errs[MODE_PAPER]  # ext_gain_yaw = 2 /s on cr_vehicle2
    est = run_obs(bo, p_cr2, MODE_EXTENDED, r_err=0.05)
    assert np.abs(est["x"][200:800, S.R] - bo["x"][200:800, S.R]).max() < 1.5 * errs[MODE_PAPER]


def test_rk4_matches_euler_at_1ms(bo, p_cr2, run_obs):
    p = p_cr2.copy()
    p[P_INTEGRATOR] = 1.0
    a = run_obs(bo, p, MODE_PAPER, vx_err=2.0)
    b = run_obs(bo, p_cr2, MODE_PAPER, vx_err=2.0)
    late = slice(MS, None)
    assert np.abs(a["x"][late, S.VX] - b["x"][late, S.VX]).max() < 5e-3
    assert np.abs(a["x"][late, S.T : S.T + 4] - b["x"][late, S.T : S.T + 4]).max() < 60.0
