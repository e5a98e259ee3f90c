"""The IMU's mounting yaw seen from the wheels and the gyro (ecu/runtime/imuyaw.py).

The kernel's fit on synthetic turns and brakings: a turned IMU reads its angle from either
manoeuvre, a right one reads none, and the accelerometers are pending (PEND_AX | PEND_AY)
only while the fit is off. On the multi-body plant (the paper's braking in turn, vehicle 2,
realistic sensors, seed 1: the fit's limits were measured on seed 0), in the ekf mode (the
default) and the paper mode: an IMU turned by 5 deg from 2 s (in the turn-in) is pending
before the braking at 4 s and through it, and flags nothing; Fx and the torques are not sent
VALID while it is; fault-free, the fit stays under its limit and nothing of it is pending.
(What was sent VALID in the 1.2 s before the fit's verdict still carries the fault: the ekf's
torque RMS 23.6 N m against 12.1 fault-free on this seed.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER, new_input, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import imuyaw
from vecu.ecu.runtime.iomap import QI_FX, QI_T
from vecu.ecu.runtime.pending import PEND_AX, PEND_AY
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_IMU_YAW_MDEG, C_PENDING, new_counters
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0
BRAKING = 4.0  # [s] the scenario's brake pedal
BOTH = PEND_AX | PEND_AY
G = ob.X_INTEG


# --- the kernel -------------------------------------------------------------------------------


def _drive(
    psi_deg: float, ax: float, ay: float, v: float, cycles: int, judged: bool = True, vy=0.0
):
    """``cycles`` of a steady manoeuvre (body dv/dt = ax, ay [m/s^2] at speed v [m/s], yaw rate
    ay / v, the observer's Vy ``vy`` [m/s]: the body's f_x is ax - r Vy) read by an IMU turned
    by psi_deg; returns (x, c, the pending bits of the last cycle)."""
    u, x, c = new_input(), new_state(), new_counters()
    s, co = math.sin(math.radians(psi_deg)), math.cos(math.radians(psi_deg))
    r = ay / v
    fx = ax - r * vy
    for _ in range(cycles):
        c[C_PENDING] = 0
        x[ob.VY] = vy
        u[ob.AX], u[ob.AY] = co * fx + s * ay, -s * fx + co * ay
        imuyaw.mounting_yaw(u, x, c, G, v, r, ax, judged)
    return x, c, int(c[C_PENDING])


@pytest.mark.parametrize("psi", [5.0, -5.0])
@pytest.mark.parametrize(("ax", "ay"), [(0.0, 5.0), (0.0, -4.0), (-6.0, 0.0), (3.0, 0.0)])
def test_a_turned_imu_reads_its_angle_in_a_turn_or_a_speed_change(psi, ax, ay):
    _, c, pend = _drive(psi, ax, ay, 20.0, 400)
    assert c[C_IMU_YAW_MDEG] == pytest.approx(1000.0 * psi, abs=20.0)
    assert pend == BOTH, "both accelerometers pending"


@pytest.mark.parametrize(("ax", "ay"), [(0.0, 5.0), (-6.0, 0.0)])
def test_a_right_imu_reads_none_and_nothing_is_pending(ax, ay):
    _, c, pend = _drive(0.0, ax, ay, 20.0, 400)
    assert abs(c[C_IMU_YAW_MDEG]) < 20 and pend == 0
    _, c, pend = _drive(2.0, ax, ay, 20.0, 400)  # within the fault-free spread: not pending
    assert c[C_IMU_YAW_MDEG] == pytest.approx(2000.0, abs=20.0) and pend == 0


def test_the_sideslip_is_no_mounting_yaw():
    # a turn with 1.5 m/s of Vy at 20 m/s: ax reads -r Vy = +0.375 m/s^2 (4.3 deg of ay 5)
    _, c, pend = _drive(0.0, 0.0, 5.0, 20.0, 400, vy=-1.5)
    assert abs(c[C_IMU_YAW_MDEG]) < 20 and pend == 0


def test_no_verdict_before_the_evidence_and_none_while_not_judged():
    # a 2 m/s^2 braking: its information saturates at 2 of the 4 m^2/s^4 s needed
    _, c, pend = _drive(5.0, -2.0, 0.0, 20.0, 100)
    assert c[C_IMU_YAW_MDEG] == 0 and pend == 0, "1 s of a mild braking is not enough"
    _, c, pend = _drive(5.0, 0.0, 5.0, 20.0, 400, judged=False)
    assert c[C_IMU_YAW_MDEG] == 0 and pend == 0, "an input out or held: no fit"
    _, c, pend = _drive(5.0, 0.0, 5.0, 2.0, 400)
    assert c[C_IMU_YAW_MDEG] == 0 and pend == 0, "below MY_V: no fit"


def test_an_imu_turned_in_a_long_turn_is_pending_within_its_forgetting():
    # 2 s of a 5 m/s^2 turn read right fill the fit, then the IMU reads 5 deg turned in the same
    # turn: the fit forgets the right samples over MY_TAU (0.5 s: 3 deg after 0.5 ln 2.5 =
    # 0.46 s, the inputs' 0.1 s low-pass on top); with 1 s of forgetting it took 1.0 s
    u, x, c = new_input(), new_state(), new_counters()
    s, co = math.sin(math.radians(5.0)), math.cos(math.radians(5.0))
    first = None
    for k in range(400):
        turned = k >= 200
        c[C_PENDING] = 0
        u[ob.AX], u[ob.AY] = (s * 5.0, co * 5.0) if turned else (0.0, 5.0)
        imuyaw.mounting_yaw(u, x, c, G, 20.0, 0.25, 0.0, True)
        if k < 200:
            assert c[C_PENDING] == 0, "right: nothing pending"
        elif first is None and c[C_PENDING] == BOTH:
            first = k - 200
    assert first is not None and first * 0.01 < 0.7, f"pending {first} cycles after the turn"


def test_the_pending_clears_with_hysteresis_when_the_fit_comes_back():
    u, x, c = new_input(), new_state(), new_counters()
    s = math.sin(math.radians(5.0))

    def turn(sin_psi: float, n: int) -> list[int]:
        out = []
        for _ in range(n):
            c[C_PENDING] = 0
            u[ob.AX], u[ob.AY] = sin_psi * 5.0, 5.0
            imuyaw.mounting_yaw(u, x, c, G, 20.0, 0.25, 0.0, True)
            out.append(int(c[C_PENDING]))
        return out

    assert turn(s, 300)[-1] == BOTH
    back = turn(0.0, 600)  # the IMU right again (remounted): the fit forgets over MY_TAU
    fits = np.array(back)
    assert fits[-1] == 0, "cleared once the fit is back"
    first_clear = int(np.flatnonzero(fits == 0)[0])
    # the fit decays from 5 deg over MY_TAU: pending on after it fell under 2 deg (below
    # MY_PENDING, above MY_RELEASE)
    tau = imuyaw.MY_TAU / 0.01
    assert first_clear > tau * math.log(5.0 / 2.0), "held until it fell below MY_RELEASE"


# --- the multi-body plant ---------------------------------------------------------------------


class Run:
    """One run: per cycle the quality codes, SENSOR_FAULT, C_PENDING and C_IMU_YAW_MDEG."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("paper_braking_in_turn", mode=MODES[mode], vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        counters = (C_PENDING, C_IMU_YAW_MDEG)
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, counters)
        self.pending, self.mdeg = c[:, 0], c[:, 1]


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> tuple[Run, Run]:
    turned = (SensorFault("imu_yaw", size=5.0, onset=ONSET),)
    return Run(request.param), Run(request.param, turned)


def test_a_turned_imu_is_pending_before_the_braking_and_through_it(runs):
    _, rec = runs
    after = rec.t >= ONSET
    both = after & ((rec.pending & BOTH) == BOTH)
    assert both.any(), "the accelerometers are pending"
    first = rec.t[np.flatnonzero(both)[0]]
    assert first - ONSET < 1.5 and first < BRAKING, "pending before the braking starts"
    braking = (rec.t >= BRAKING) & (rec.t < BRAKING + 2.0)
    assert both[braking].all(), "and through the braking"
    assert rec.mdeg[-1] == pytest.approx(5000.0, abs=1500.0), "the fit reads the angle"
    assert not rec.fault.any(), "pending is no fault"
    for qi in (QI_FX, QI_FX + 3, QI_T, QI_T + 3):
        assert (rec.q[both, qi] != Q_VALID).all(), "what rests on ax is not VALID"


def test_fault_free_the_fit_stays_under_its_limit(runs):
    clean, _ = runs
    assert np.abs(clean.mdeg).max() < 1000.0 * math.degrees(math.atan(imuyaw.MY_PENDING))
    assert not ((clean.pending & BOTH) == BOTH).any()
