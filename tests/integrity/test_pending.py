"""Checks on their way to a verdict (ecu/runtime/pending.py) on the multi-body plant.

The rear right wheel reading 1.5 % fast from 2 s into the hard braking with release (vehicle 2,
realistic sensors) is named by the rear axle's left/right consistency 0.73 s after the onset;
its residual passed half of its limit after 0.2 s. Meanwhile the rear axle's check is
*pending*: the estimates resting on that axle (Vx, and every wheel's Fx and torque: the
observer's Vx carries RR's error into every slip) are sent DEGRADED, SENSOR_FAULT stays 0, and
in the ekf mode what is still sent VALID of RR's Fx and torque and of the front torques stays
within the issue's 1.5x of the fault-free run. Without the pending stage the ekf sent RR's Fx
379 N off VALID (fault-free worst 181); with the rear axle's pending on the rear wheels only,
the front torques went out VALID 76 N m RMS off until the verdict (38 before the onset); the
paper mode's figures do not move in this run.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime.iomap import QI_FX, QI_T, QI_VX
from vecu.ecu.runtime.pending import PEND_AXLE
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_PENDING
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.bench.valid_metrics import KEYS
from vecu.tools.rig.embedded import EmbeddedRun

ONSET = 2.0
SCENARIO = "hard_braking_release"
MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
FAULT = (SensorFault("wheel_scale", wheels=("RR",), size=0.015, onset=ONSET),)
REAR = PEND_AXLE << 1  # the rear axle's bit of C_PENDING


class Run:
    """One run of the scenario: quality codes, SENSOR_FAULT and C_PENDING per cycle."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun(SCENARIO, mode=MODES[mode], vehicle=2,
                          sensors=SensorConfig(faults=faults), bus="lockstep")  # fmt: skip
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_PENDING,))
        self.pending = c[:, 0]

    def valid_max(self, key: str) -> float:
        """The largest error of ``key`` sent VALID from the onset on (0 if never)."""
        ok = (self.res.t >= ONSET) & (self.q[:, KEYS.index(key)] == Q_VALID)
        err = np.abs(self.res.est[key] - self.res.truth[key])[ok]
        return float(np.nanmax(err)) if err.size else 0.0


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> tuple[str, Run, Run]:
    return request.param, Run(request.param), Run(request.param, FAULT)


def test_the_rear_axle_is_pending_well_before_the_verdict_and_flags_nothing(runs):
    _, _, rec = runs
    after = rec.t >= ONSET
    verdict = np.flatnonzero(after & (rec.fault == 1))
    assert verdict.size, "the wheel is named"
    before = after & (rec.t < rec.t[verdict[0]])
    rear = before & ((rec.pending & REAR) != 0)
    assert rear.sum() >= 20, "the rear axle's check is pending 0.2 s or more before its verdict"
    assert (rec.fault[rear] == 0).all(), "a pending check is no fault"
    for qi in (QI_VX, *(QI_FX + k for k in range(4)), *(QI_T + k for k in range(4))):
        # every wheel's Fx and torque: the observer's Vx carries RR's error into every slip
        assert (rec.q[rear, qi] != Q_VALID).all(), "what rests on a pending axle is not VALID"


@pytest.mark.parametrize("runs", ["ekf"], indirect=True)  # (paper: no change, docstring)
def test_what_the_ekf_still_sends_valid_stays_within_one_and_a_half_fault_free(runs):
    _, clean, rec = runs
    for key in ("fx_RR", "torque_RR", "torque_FL", "torque_FR"):
        assert rec.valid_max(key) <= 1.5 * clean.valid_max(key), key


def test_fault_free_the_checks_are_seldom_pending(runs):
    _, clean, _ = runs
    assert not clean.fault.any()
    share = float(np.mean(clean.pending[clean.t >= 1.0] != 0))
    assert share < 0.03, f"pending on {share:.1%} of a fault-free run's cycles"
