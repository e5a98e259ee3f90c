"""Two wheels of one side swapped (ecu/runtime/wheelswap.py, pending.py).

The kernel on set residuals: both axles' mild-driving left/right residuals of opposite signs,
the smaller beyond SWAP_PENDING, keep both axles pending (PEND_AXLE of each); the same sign
(the gyro's signature), one axle alone (one wheel's), a smaller one, a wheel already flagged
or an axle out do not. On the multi-body plant (the paper's braking in turn, vehicle 2,
realistic sensors, seed 1: the limit was measured on seed 0), in the ekf mode (the default)
and the paper mode: FL and RL swapped from 2 s keep both axles pending before the braking
starts at 4 s and through it, and no Fx or torque is sent VALID meanwhile; FR and RR swapped
within 0.1 s of the braking's start; fault-free, never. (Before this, the ekf sent the
torques 34 N m RMS against 14 fault-free VALID on vehicle 1, seed 0.)
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import wheelswap
from vecu.ecu.runtime.integrity_slots import I_CONS_M
from vecu.ecu.runtime.iomap import QI_BETA, QI_FX, QI_T, QI_VX, QI_VY
from vecu.ecu.runtime.pending import PEND_AXLE
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_AXLE_FLAG, C_INCONSISTENT, C_PENDING, new_counters
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
G = ob.X_INTEG
BOTH = PEND_AXLE | PEND_AXLE << 1
ONSET = 2.0
BRAKING = 4.0  # [s] the scenario's brake pedal
LIM = wheelswap.SWAP_PENDING


# --- the kernel -------------------------------------------------------------------------------


def _judge(d_front: float, d_rear: float, flagged: int = -1, axle_out: int = -1) -> int:
    x, c = new_state(), new_counters()
    x[G + I_CONS_M], x[G + I_CONS_M + 1] = d_front, d_rear
    if flagged >= 0:
        c[C_INCONSISTENT + flagged] = 1
    if axle_out >= 0:
        c[C_AXLE_FLAG + axle_out] = 1
    said = wheelswap.swapped_pair(x, c, G)
    assert said == (int(c[C_PENDING]) == BOTH)
    return int(c[C_PENDING])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_opposite_residuals_on_both_axles_keep_both_pending(sign):
    assert _judge(sign * 1.5 * LIM, -sign * 2.5 * LIM) == BOTH


@pytest.mark.parametrize(
    ("d_front", "d_rear", "why"),
    [
        (2.0 * LIM, 2.0 * LIM, "the same sign: both axles off the gyro the same way"),
        (3.0 * LIM, -0.5 * LIM, "one axle off alone: one wheel"),
        (0.8 * LIM, -3.0 * LIM, "the smaller below the limit"),
        (0.0, 0.0, "right wheels"),
    ],
)
def test_other_residuals_are_no_swap(d_front, d_rear, why):
    assert _judge(d_front, d_rear) == 0, why


def test_no_swap_pending_beside_a_named_wheel_or_an_axle_out():
    for k in range(4):
        assert _judge(2.0 * LIM, -2.0 * LIM, flagged=k) == 0, f"wheel {k} flagged"
    for axle in range(2):
        assert _judge(2.0 * LIM, -2.0 * LIM, axle_out=axle) == 0, f"axle {axle} out"


# --- the multi-body plant ---------------------------------------------------------------------


class Run:
    """One run: per cycle the quality codes, SENSOR_FAULT and C_PENDING."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("paper_braking_in_turn", mode=MODES[mode], vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_PENDING,))
        self.both = (c[:, 0] & BOTH) == BOTH


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> dict[str, Run]:
    mode = request.param
    return {
        "none": Run(mode),
        "left": Run(mode, (SensorFault("wheel_swap", ("FL", "RL"), onset=ONSET),)),
        "right": Run(mode, (SensorFault("wheel_swap", ("FR", "RR"), onset=ONSET),)),
    }


def _fx_and_torques_not_valid(run: Run) -> None:
    for qi in (QI_VX, QI_VY, QI_BETA):
        assert (run.q[run.both, qi] != Q_VALID).all(), "Vx, Vy or the sideslip sent VALID"
    for w in range(4):
        for qi in (QI_FX + w, QI_T + w):
            assert (run.q[run.both, qi] != Q_VALID).all(), "an Fx or torque sent VALID"


def test_left_wheels_swapped_pend_before_the_braking_and_through_it(runs):
    rec = runs["left"]
    assert rec.both.any(), "both axles pending"
    first = rec.t[np.flatnonzero(rec.both)[0]]
    assert ONSET < first < BRAKING, f"pending at {first:.2f} s: before the braking"
    braking = (rec.t >= BRAKING) & (rec.t < BRAKING + 2.0)
    assert rec.both[braking].all(), "and through the braking"
    _fx_and_torques_not_valid(rec)


def test_right_wheels_swapped_pend_at_the_braking(runs):
    rec = runs["right"]
    braking = (rec.t >= BRAKING + 0.1) & (rec.t < BRAKING + 2.0)
    assert rec.both[braking].all(), "pending from the braking's first 0.1 s on"
    _fx_and_torques_not_valid(rec)


def test_fault_free_no_swap(runs):
    assert not runs["none"].both.any()
