"""The gyro's check on its way to a verdict (PEND_GYRO, ecu/runtime/quality.py).

The rule on its own: a pending gyro lowers the yaw rate, the yaw angle, Vy, the sideslip and
Fy to DEGRADED in every mode, and Vx too in the ekf mode (its Vx takes the gyro in: r Vy in
dVx/dt, the wheels' r E), not in the paper mode. On the multi-body plant (a sine with dwell,
vehicle 2, realistic sensors, seed 1), ekf mode: a gyro offset of 5 deg/s from 2 s keeps the
gyro pending before its verdict, and Vx is not sent VALID meanwhile (seed 0 sent it 0.10 m/s
off VALID, fault-free 0.040); fault-free the gyro is seldom pending.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime import quality
from vecu.ecu.runtime.iomap import N_QUALITY, QI_BETA, QI_FX, QI_R, QI_VX, QI_VY, QI_YAW
from vecu.ecu.runtime.pending import PEND_GYRO
from vecu.ecu.runtime.quality import Q_DEGRADED, Q_VALID
from vecu.ecu.runtime.slots import C_PENDING, new_counters
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

ONSET = 2.0


@pytest.mark.parametrize("mode", [MODE_EKF, MODE_PAPER])
def test_a_pending_gyro_lowers_what_rests_on_it(mode):
    c = new_counters()
    c[C_PENDING] = PEND_GYRO
    q = np.zeros(N_QUALITY, dtype=np.int8)
    quality._pending(c, q, mode)
    for qi in (QI_R, QI_YAW, QI_VY, QI_BETA):
        assert q[qi] == Q_DEGRADED
    assert q[QI_VX] == (Q_DEGRADED if mode == MODE_EKF else Q_VALID), "Vx: the ekf's only"
    assert q[QI_FX] == Q_VALID, "the forces along x do not rest on the gyro"


class Run:
    def __init__(self, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("sine_with_dwell", mode=MODE_EKF, vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_PENDING,))
        self.gyro = (c[:, 0] & PEND_GYRO) != 0


@pytest.fixture(scope="module")
def runs() -> tuple[Run, Run]:
    offset = (SensorFault("gyro_offset", size=math.radians(5.0), onset=ONSET),)
    return Run(), Run(offset)


def test_a_gyro_offset_pends_before_its_verdict_with_vx_not_valid(runs):
    _, rec = runs
    after = rec.t >= ONSET
    named = np.flatnonzero(after & (rec.fault == 1))
    before = after & (rec.t < rec.t[named[0]]) if named.size else after
    pending = before & rec.gyro
    assert pending.sum() >= 10, "the gyro is pending 0.1 s or more before its verdict"
    for qi in (QI_VX, QI_R, QI_YAW, QI_VY):
        assert (rec.q[pending, qi] != Q_VALID).all(), "what rests on the gyro is not VALID"


def test_fault_free_the_gyro_is_seldom_pending(runs):
    clean, _ = runs
    share = float(np.mean(clean.gyro[clean.t >= 1.0]))
    assert share < 0.02, f"the gyro pending on {share:.1%} of a fault-free run's cycles"
