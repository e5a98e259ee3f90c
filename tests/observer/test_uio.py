"""The UIO (eq. 47/48): its claims on the multi-body plant, and its equations on its own model.

On the CommonRoad multi-body plant (``tools.rig.embedded``, the paper's braking in turn, ideal
sensors: the DBC's quantization only, so that what is judged is the observer, not the
sensors), which is not the observer's model: the paper mode recovers the torques and states,
converges from a wrong state, the extended mode pulls a wrong yaw rate in faster, RK4 and
Euler agree. Bounds are the figures measured when they were set (given beside each) with a
margin of about 2x; the runs are deterministic (lockstep).

On data of its own model (``conftest``, the BO oracle) the paper mode must recover torques and
states exactly, and the extended mode must reduce to it: a check of the equations, which only
the model itself can give.
"""

from __future__ import annotations

import functools

import numpy as np

from vecu.ecu.observer import MODE_EXTENDED, MODE_PAPER
from vecu.ecu.observer import params as P
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.params import P_INTEGRATOR
from vecu.ecu.runtime import slots as rs
from vecu.tools.rig.embedded import EmbeddedRun

MS = 1000  # samples per second (1 ms steps)
CYCLE = 0.01  # [s] one ECU cycle on the plant
KICK_T = 2.5  # [s] a state knocked off here: in the 100 m turn, before the braking at 4 s
KICK_K = round(KICK_T / CYCLE)


def _kick_vx(x: np.ndarray) -> None:
    x[S.VX] += 2.0  # [m/s]


def _kick_r(x: np.ndarray) -> None:
    x[S.R] += 0.05  # [rad/s]


def _no_yaw_gain(p: np.ndarray) -> None:
    """The extended mode without its yaw-rate correction (ext_gain_yaw = 0)."""
    p[P.P_EXT_K_R] = 0.0


def _rk4(p: np.ndarray) -> None:
    p[P_INTEGRATOR] = 1.0


@functools.cache
def _on_plant(mode: int, kick=None, pmod=None, duration: float | None = None) -> dict:
    """The paper's braking in turn on the multi-body plant, ideal sensors; ``kick`` knocks the
    observer's state at KICK_T, ``pmod`` changes its parameters. Per cycle: the errors of the
    sent estimates against the truth, CONVERGED and the observer's wheel quality codes."""
    run = EmbeddedRun("paper_braking_in_turn", mode=mode, sensors="ideal", truth=False,
                      duration=duration)  # fmt: skip
    if pmod is not None:
        pmod(run.ecu.p)
    conv, quality, inner = [], [], run.cycle

    def cycle(k: int, t_ns: int) -> None:
        if kick is not None and k == KICK_K:
            kick(run.ecu.x)
        inner(k, t_ns)
        conv.append(run.ecu.c[rs.C_CONVERGED])
        quality.append(run.ecu.y[S.QUALITY : S.QUALITY + 4].copy())

    run.cycle = cycle
    res = run.run()
    n = res.est["vx"].size  # err[k]: the estimate sent in cycle k against its truth
    err = {k: res.est[k] - res.truth[k] for k in res.est}
    err["torque"] = np.max([np.abs(err[f"torque_{w}"]) for w in S.WHEELS], axis=0)
    err["fx"] = np.max([np.abs(err[f"fx_{w}"]) for w in S.WHEELS], axis=0)
    return {"t": np.arange(n) * CYCLE, "err": err, "est": res.est, "conv": np.array(conv[:n]),
            "quality": np.array(quality[:n])}  # fmt: skip


def _max(run: dict, key: str, t0: float, t1: float) -> float:
    m = (run["t"] >= t0) & (run["t"] < t1)
    return float(np.nanmax(np.abs(run["err"][key][m])))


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


# --- on the multi-body plant ----------------------------------------------------------------
def test_paper_mode_recovers_torques_and_states_on_the_multibody_plant():
    run = _on_plant(MODE_PAPER)
    # in the turn, before the braking (measured: Vx 0.0046 m/s, Vy 0.011 m/s, r 0.0019 rad/s,
    # T 14 N m, Fx 43 N; the model's own data: 1e-6 and 1e-3)
    assert _max(run, "vx", 1.5, 4.0) < 0.01  # [m/s]
    assert _max(run, "vy", 1.5, 4.0) < 0.025  # [m/s]
    assert _max(run, "yaw_rate", 1.5, 4.0) < 0.004  # [rad/s]
    assert _max(run, "torque", 1.5, 4.0) < 30.0  # [N m]
    assert _max(run, "fx", 1.5, 4.0) < 90.0  # [N]
    # the 0.2 s brake ramp: T^ lags it (measured 78 N m), and after it (57 N m)
    assert _max(run, "torque", 4.0, 4.5) < 150.0
    assert _max(run, "torque", 4.5, 99.0) < 120.0
    t = run["t"]
    assert np.all(run["quality"][t >= 2.0] == S.Q_OK)
    assert np.all(run["conv"][t >= 1.0] == 1)  # the flag holds, the brake ramp included


def test_converges_from_a_wrong_state_on_the_multibody_plant():
    """Vx^ knocked 2 m/s off in the turn: pulled in within about 0.5 s (SPEC: 0.3-0.9 s)."""
    run = _on_plant(MODE_PAPER, _kick_vx, duration=4.0)
    e, t, conv = run["err"]["vx"], run["t"], run["conv"]
    assert abs(e[KICK_K]) > 1.9
    assert abs(e[KICK_K + 50]) < 0.03  # [m/s] at 0.5 s (measured 0.011)
    assert _max(run, "vx", KICK_T + 1.0, 4.0) < 0.01  # from 1 s on (measured 0.0046)
    assert _max(run, "torque", KICK_T + 1.0, 4.0) < 30.0  # [N m] from 1 s on (measured 14)
    assert conv[KICK_K - 1] == 1 and conv[KICK_K + 10] == 0  # dropped (at 0.05 s)
    back = KICK_K + int(np.argmax(conv[KICK_K + 10 :] == 1)) + 10
    assert 0.2 < t[back] - KICK_T < 1.0  # set again once the innovation settled (0.37 s)
    assert np.all(conv[back:] == 1)


def test_extended_mode_uses_the_yaw_rate_on_the_multibody_plant():
    """r^ knocked 0.05 rad/s off in the turn is pulled to the measured yaw rate faster by the
    extended mode's yaw-rate correction: the largest error 0.2-0.4 s after the kick (measured
    0.0011 rad/s; without the correction, ext_gain_yaw = 0, 0.0021: 0.54; the paper mode
    0.0034: 0.33, its other corrections alone 0.62; afterwards all are at the plant's model
    error, 0.0012)."""
    err = {}
    for name, mode, pmod in (("paper", MODE_PAPER, None), ("extended", MODE_EXTENDED, None),
                             ("no yaw gain", MODE_EXTENDED, _no_yaw_gain)):  # fmt: skip
        run = _on_plant(mode, _kick_r, pmod, duration=4.0)
        assert abs(run["err"]["yaw_rate"][KICK_K]) > 0.04
        err[name] = _max(run, "yaw_rate", KICK_T + 0.2, KICK_T + 0.4)
    assert err["extended"] < 0.7 * err["no yaw gain"], err  # ext_gain_yaw = 2 /s, cr_vehicle2
    assert err["extended"] < 0.5 * err["paper"], err


def test_rk4_matches_euler_at_1ms_on_the_multibody_plant():
    a = _on_plant(MODE_PAPER, _kick_vx, _rk4, duration=4.0)["est"]
    b = _on_plant(MODE_PAPER, _kick_vx, duration=4.0)["est"]
    # measured: 0.0020 m/s and 24 N m (on the model's own data 5e-3 and 60 were the bounds)
    assert np.nanmax(np.abs(a["vx"] - b["vx"])) < 5e-3
    for w in S.WHEELS:
        assert np.nanmax(np.abs(a[f"torque_{w}"] - b[f"torque_{w}"])) < 60.0
