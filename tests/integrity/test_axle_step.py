"""A step of one axle's scale (ecu/runtime/axlestep.py, pending.py).

The kernel on synthetic wheel speeds: both wheels of an axle stepping by 3 % in one cycle keep
both axles pending (PEND_AXLE for each); one wheel's step, a 1 % step, every wheel's step (the
common scale's) or a wheel locking over several cycles do not; the pending goes when the
wheels step back, when the axle is named, or when the front/rear check's mild driving shows
the axles agree. On the multi-body plant (hard braking with release, vehicle 2, realistic
sensors, seed 1: the limit was measured on seed 0), in the ekf mode (the default) and the
paper mode: the rear axle 3 % fast from 2 s, in the braking, is pending from its cycle until
the front/rear check names it after the release, and Vx, Vy, the sideslip, every Fx and
torque are not sent
VALID meanwhile; fault-free, no axle step. (Before this, the ekf sent Vx 0.2 m/s, the front
Fx 900-1050 N and its torques 300-340 N m off VALID in those 0.8 s, seed 0.)
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import record, run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER, new_input, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_RR, load_params
from vecu.ecu.runtime import axlestep
from vecu.ecu.runtime.integrity_slots import I_AS_STEP, I_FR, I_MILD_T
from vecu.ecu.runtime.iomap import QI_BETA, QI_FX, QI_T, QI_VX, QI_VY
from vecu.ecu.runtime.pending import PEND_AXLE
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import (
    C_AGE,
    C_AXLE_FLAG,
    C_PENDING,
    G_FR_TAU,
    IN_WSF,
    IN_WSR,
    new_config,
    new_counters,
)
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0
G = ob.X_INTEG
DT = 0.01
BOTH = PEND_AXLE | PEND_AXLE << 1


class Wheels:
    """The kernel on four wheel speeds [m/s] of a car at ``ax`` [m/s^2], one cycle a call."""

    def __init__(self, v: float = 20.0):
        self.u, self.x, self.c = new_input(), new_state(), new_counters()
        self.p, self.cfg = load_params("cr_vehicle1").to_array(), new_config()
        self.v = np.full(4, v)

    def cycle(self, ax: float = 0.0, scale=None, lock: float = 0.0) -> int:
        """One cycle; ``scale`` multiplies the wheels' speeds from now on, ``lock`` [m/s] more
        off the rear wheels' this cycle (a wheel locking); returns the pending bits."""
        self.v += ax * DT
        self.v[2:] -= lock
        read = self.v * (1.0 if scale is None else np.asarray(scale))
        self.u[ob.AX] = ax
        for k in range(4):
            self.u[ob.OMEGA + k] = read[k] / self.p[P_RR + k]
        self.c[C_AGE + IN_WSF] = self.c[C_AGE + IN_WSR] = 0
        self.c[C_PENDING] = 0
        axlestep.axle_step(self.u, self.x, self.p, self.c, self.cfg, True, float(read.mean()))
        return int(self.c[C_PENDING])


def _after(scale, cycles: int = 30) -> list[int]:
    w = Wheels()
    for _ in range(10):
        assert w.cycle() == 0
    return [w.cycle(scale=scale) for _ in range(cycles)]


@pytest.mark.parametrize("scale", [[1.0, 1.0, 1.03, 1.03], [0.97, 0.97, 1.0, 1.0]])
def test_an_axle_stepping_by_3_percent_keeps_both_axles_pending(scale):
    assert all(p == BOTH for p in _after(scale))


@pytest.mark.parametrize(
    "scale",
    [[1.0, 1.0, 1.01, 1.01], [1.0, 1.0, 1.03, 1.0], [1.03] * 4, [1.0, 1.0, 1.03, 0.99]],
    ids=["1pct", "one_wheel", "every_wheel", "not_both_wheels"],
)
def test_what_is_no_step_of_one_axle_does_not_pend(scale):
    assert not any(_after(scale))


def test_a_wheel_locking_over_cycles_is_no_step():
    w = Wheels()
    for _ in range(10):
        w.cycle(-7.0)
    ramp = [w.cycle(-7.0, lock=0.1 * (i + 1)) for i in range(6)]  # 0.1 .. 0.6 m/s a cycle
    assert not any(ramp)


def test_the_catch_up_after_an_outage_is_no_step():
    # an outage (the ECU coasted: ``cycle``, ``integrity.reprime``) while the wheels locked
    # and turned again: their first readings after it jumped (vehicle 3: 4.4 m/s in a frame)
    from vecu.ecu.runtime.integrity import reprime

    w = Wheels()
    for _ in range(10):
        w.cycle()
    reprime(w.x)
    assert w.cycle(scale=[1.0, 1.0, 0.95, 0.95]) == 0


def test_the_pending_goes_when_stepped_back_named_or_the_axles_agree():
    w = Wheels()
    for _ in range(10):
        w.cycle()
    rear = [1.0, 1.0, 1.03, 1.03]
    assert w.cycle(scale=rear) == BOTH
    assert w.cycle() == 0, "stepped back"
    assert w.cycle() == 0 and w.cycle(scale=rear) == BOTH, "out of a quiet frame again"
    w.x[G + I_MILD_T] = axlestep.EXPLAIN_MILD * w.cfg[G_FR_TAU]
    w.x[G + I_FR] = 0.0  # the front/rear check's mild driving: the axles agree
    assert w.cycle(scale=rear) == 0, "explained"
    w.x[G + I_MILD_T] = 0.0
    assert w.cycle() == BOTH, "the step back to 1.0 is a step again"
    w.c[C_AXLE_FLAG + 1] = 1  # the front/rear check named the rear axle
    assert w.cycle() == 0 and w.x[G + I_AS_STEP + 1] == 0.0, "named"


# --- the multi-body plant ---------------------------------------------------------------------


class Run:
    """One run: per cycle the quality codes, SENSOR_FAULT, the axles' flags and the axle
    step's states."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("hard_braking_release", mode=MODES[mode], vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        steps = record(run, lambda r: float(r.ecu.x[G + I_AS_STEP + 1]))
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_AXLE_FLAG + 1,))
        self.rear_flag = c[:, 0] > 0
        self.step = np.array([s for _, s in steps])[: self.t.size] != 0.0


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> tuple[Run, Run]:
    rear = (SensorFault("wheel_scale", ("RL", "RR"), 0.03, ONSET),)
    return Run(request.param), Run(request.param, rear)


def test_the_rear_axle_3_percent_off_pends_until_it_is_named(runs):
    _, rec = runs
    after = rec.t >= ONSET
    first = np.flatnonzero(after & rec.step)
    named = np.flatnonzero(after & rec.rear_flag)
    assert first.size and rec.t[first[0]] - ONSET < 0.03, "pending from the step's cycle"
    assert named.size and rec.t[named[0]] - rec.t[first[0]] > 0.3, "named long after"
    between = (rec.t >= rec.t[first[0]]) & (rec.t < rec.t[named[0]])
    assert rec.step[between].all(), "pending until it is named"
    assert not rec.fault[between].any(), "pending is no fault"
    for qi in (QI_VX, QI_VY, QI_BETA, *range(QI_FX, QI_FX + 4), *range(QI_T, QI_T + 4)):
        assert (rec.q[between, qi] != Q_VALID).all(), "Vx, Vy, every Fx and torque not VALID"


def test_fault_free_no_axle_steps(runs):
    clean, _ = runs
    assert not clean.step.any()
