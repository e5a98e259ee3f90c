"""Rules of the ekf mode's cycle (``ecu.observer.ekf.ekf_cycle``, its docstring's steps) that
whole runs rarely reach, on synthetic steady straight driving (``ekf_cycle`` alone, no plant):

  * an input the integrity monitor takes out fed the filter until it was found: the cycle it is
    taken out, the torques' covariance is opened (step 2), so their stated sigma covers it;
  * the yaw angle is the gyro integrated less its learnt offset (step 5);
  * a covariance that lost a variance's sign restarts the filter, like a runaway state;
  * a tire using 90 % of its friction peak, longitudinal, lateral or both, is flagged
    Q_PAST_PEAK (step 6), one well inside it is not;
  * a wheel whose samples the innovation gate keeps refusing is no consistent filter: its
    low-passed NIS counts the refused innovations, and CONVERGED drops;
  * an ABS wheel speed is ``abs_age`` old when its frame is sent (step 2: predicted with the
    measured ax), and the estimates are for the instant one cycle on (step 6): in a steady
    deceleration the wheel speeds sent lead the measured ones by about age + one cycle.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import load_params, new_input, new_output, new_state
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf import OPEN_T, USAGE_PEAK, ekf_cycle
from vecu.ecu.observer.ekf_params import P_K_AGE, P_K_TIRE
from vecu.ecu.observer.ekf_slots import A_NIS, A_OUT, A_RESETS, KBR, KFX, KFY, KVX, XAUX, XK, XP
from vecu.ecu.observer.uio import steering_to_road_wheel

NK = S.NK
R = 0.344  # [m] rolling radius of cr_vehicle2
V = 20.0  # [m/s]
DT = 0.01  # [s] one cycle


def _settled(bias: float = 0.0, cycles: int = 150):
    """cr_vehicle2's filter after ``cycles`` of straight driving at V (gyro offset ``bias``)."""
    p = load_params("cr_vehicle2").to_array()
    x, u, y = new_state(), new_input(), new_output()
    u[S.OMEGA : S.OMEGA + 4] = V / R
    u[S.YAW_RATE] = bias
    steering_to_road_wheel(0.0, p, u)
    for _ in range(cycles):
        ekf_cycle(x, u, p, y, False)
    return p, x, u, y


def _P(x: np.ndarray) -> np.ndarray:
    return x[XP : XP + NK * NK].reshape(NK, NK)


@pytest.mark.parametrize("bit", [2, 4, 5], ids=["wheel-RL", "gyro", "ax"])
def test_an_input_taken_out_opens_the_torques_covariance(bit: int):
    p, x, u, y = _settled()
    sd_before = y[S.SD_T : S.SD_T + 4].copy()
    assert (sd_before < 0.8 * OPEN_T).all(), "steady driving: the torques are known"
    x[XAUX + A_OUT] = float(1 << bit)  # what integrity.check_wheels tells the filter
    ekf_cycle(x, u, p, y, False)
    sd = y[S.SD_T : S.SD_T + 4]
    # no measurement of this cycle tells a torque (the wheel speeds do so over cycles)
    assert (sd >= OPEN_T).all(), f"torques' sigma {sd} after an input was taken out"
    ekf_cycle(x, u, p, y, False)  # still out: opened once, not again each cycle
    assert (y[S.SD_T : S.SD_T + 4] < np.sqrt(sd**2 + 0.5 * OPEN_T**2)).all()


def test_the_yaw_angle_does_not_integrate_the_learnt_gyro_offset():
    bias = 0.004  # [rad/s] 0.23 deg/s, learnt in the first 1.5 s straight
    p, x, u, y = _settled(bias=bias)
    assert y[S.OFS_LEARNT] == 1.0 and x[XK + KBR] == pytest.approx(bias, abs=4e-4)
    psi0, n = x[S.PSI], 300
    for _ in range(n):
        ekf_cycle(x, u, p, y, False)
    drift = abs(x[S.PSI] - psi0)
    # straight: the car does not turn; the raw gyro would integrate bias * 3 s = 0.012 rad
    assert drift < 0.2 * bias * n * DT, f"yaw angle drifted {drift:.4f} rad in 3 s straight"


def test_a_negative_variance_restarts_the_filter():
    p, x, u, y = _settled()
    assert x[XAUX + A_RESETS] == 0.0
    _P(x)[KVX, KVX] = -1.0  # a covariance no longer positive: nothing it says holds
    ekf_cycle(x, u, p, y, False)
    assert x[XAUX + A_RESETS] == 1.0
    P = _P(x)
    assert np.isfinite(P).all() and (np.diag(P) >= 0.0).all()
    assert x[S.VX] == pytest.approx(V, abs=0.2)


@pytest.mark.parametrize(
    ("use_x", "use_y", "flagged"),
    [
        (0.95, 0.0, True),
        (0.0, 0.95, True),
        (0.7, 0.7, True),
        (0.6, 0.0, False),
        (0.0, 0.6, False),
        (0.5, 0.5, False),
    ],
    ids=["longitudinal", "lateral", "combined", "x-inside", "y-inside", "both-inside"],
)
def test_a_tire_near_its_friction_peak_is_flagged(use_x: float, use_y: float, flagged: bool):
    assert (use_x**2 + use_y**2 > USAGE_PEAK**2) == flagged  # the cases are what they say
    p, x, u, y = _settled()
    k = 1  # FR
    fz = y[S.FZ + k]
    assert fz > 1000.0
    x[XK + KFX + k] = use_x * p[P_K_TIRE] * fz  # peak_x * Fz
    x[XK + KFY + k] = use_y * p[P_K_TIRE + 4] * fz  # peak_y * Fz
    ekf_cycle(x, u, p, y, True)  # predicted only: the forces stay where they were put
    want = S.Q_PAST_PEAK if flagged else S.Q_OK
    assert y[S.QUALITY + k] == want
    for j in (0, 2, 3):
        assert y[S.QUALITY + j] == S.Q_OK


def test_a_wheel_the_gate_keeps_refusing_drops_converged():
    p, x, u, y = _settled(cycles=300)
    assert y[S.CONVERGED] == 1.0
    nis0 = x[XAUX + A_NIS]
    gated, conv = [], []
    for n in range(60):  # every other FL sample 5 rad/s (1.7 m/s) off: refused by the gate
        u[S.OMEGA] = V / R + (5.0 if n % 2 == 0 else 0.0)
        ekf_cycle(x, u, p, y, False)
        gated.append(y[S.GATED])
        conv.append(y[S.CONVERGED])
    assert sum(gated) >= 25, "the samples off were refused"
    assert x[XAUX + A_NIS] > 10.0 * max(nis0, 1.0), "the refused innovations count in the NIS"
    assert conv[-1] == 0.0, "a wheel the filter keeps refusing: not CONVERGED"


def test_the_wheel_speeds_sent_lead_the_abs_by_its_age_and_one_cycle():
    p, x, u, y = _settled()
    age = p[P_K_AGE]
    assert age > 0.3 * DT  # identified on cr_vehicle2 (4.9 ms): the test can tell its sign
    ax, v = -6.0, V  # [m/s^2] a steady braking, the wheels slowing with the car
    leads = []
    for n in range(150):
        v += ax * DT
        u[S.OMEGA : S.OMEGA + 4] = v / R
        u[S.AX] = ax
        ekf_cycle(x, u, p, y, False)
        if n >= 50:  # (the torques and forces have followed the braking)
            rate = ax / R  # [rad/s^2] of every wheel
            leads.append((x[S.W : S.W + 4] - u[S.OMEGA : S.OMEGA + 4]) / rate)
    lead = np.mean(leads, axis=0)
    want = age + DT
    # backwards (the age taken off) it reads about DT - age: a third of it
    assert np.all(np.abs(lead - want) < 0.5 * age), f"lead {lead} s, want about {want:.4f} s"
