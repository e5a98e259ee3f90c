"""A step of the wheels' common scale (ecu/runtime/speedscale.py ``scale_step``, pending.py).

The kernel on synthetic wheel speeds: every wheel stepping by 3 % in one cycle is pending
(PEND_SCALE), a 1 % step, one wheel's step or the car's own hard braking is not; a late
frame is allowed for; the pending goes when the wheels step back, or when the turns judge
the scale and do not see the step, and stays while they see it. On the multi-body plant
(sine with dwell, vehicle 2, realistic sensors, seed 1: the limit was measured on seed 0),
in the ekf mode (the default) and the paper mode: every wheel 3 % off from 2 s is pending
from its cycle on, Vx is not sent VALID while it is 0.3 m/s off, and nothing is flagged;
fault-free, the scale never pends. (Before this, the ekf sent Vx 0.4-0.6 m/s off VALID on
each of the integrity bench's ten runs.)
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER, new_input, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_RR, load_params
from vecu.ecu.runtime import speedscale
from vecu.ecu.runtime.integrity_slots import I_RHO, I_RHO_T
from vecu.ecu.runtime.iomap import QI_BETA, QI_VX, QI_VY
from vecu.ecu.runtime.pending import PEND_SCALE
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_AGE, C_PENDING, IN_WSF, IN_WSR, new_config, new_counters
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0
G = ob.X_INTEG
DT = 0.01


class Wheels:
    """The kernel on four wheel speeds [m/s] of a car at ``ax`` [m/s^2], one cycle a call."""

    def __init__(self, v: float = 20.0):
        self.u, self.x, self.c = new_input(), new_state(), new_counters()
        self.p, self.cfg = load_params("cr_vehicle1").to_array(), new_config()
        self.v = np.full(4, v)

    def cycle(self, ax: float = 0.0, scale=None, fresh: bool = True) -> bool:
        """One cycle; ``scale`` multiplies the wheels' speeds from now on; returns pending."""
        self.v += ax * DT
        read = self.v * (1.0 if scale is None else np.asarray(scale))
        self.u[ob.AX] = ax
        for k in range(4):
            self.u[ob.OMEGA + k] = read[k] / self.p[P_RR + k]
        self.c[C_AGE + IN_WSF] = self.c[C_AGE + IN_WSR] = 0 if fresh else 1
        self.c[C_PENDING] = 0
        speedscale.scale_step(self.u, self.x, self.p, self.c, self.cfg, True)
        return bool(self.c[C_PENDING] & PEND_SCALE)


def _after(scale, ax: float = 0.0, cycles: int = 50) -> list[bool]:
    w = Wheels()
    for _ in range(10):
        assert not w.cycle(ax)
    return [w.cycle(ax, scale) for _ in range(cycles)]


def test_every_wheel_stepping_by_3_percent_pends_from_its_cycle():
    assert all(_after([1.03] * 4))
    assert all(_after([0.97] * 4)), "either way"


@pytest.mark.parametrize(
    "scale",
    [[1.01] * 4, [1.12, 1.0, 1.0, 1.0], [1.0, 1.0, 1.03, 1.03], [1.03, 1.03, 1.03, 0.99]],
    ids=["1pct", "one_wheel_12pct", "one_axle", "not_every_wheel"],
)
def test_what_is_no_step_of_the_common_scale_does_not_pend(scale):
    assert not any(_after(scale))


def test_the_cars_own_braking_is_no_step():
    assert not any(_after(None, ax=-12.0))  # 0.12 m/s a cycle at 20 m/s: 0.6 %
    assert all(_after([1.03] * 4, ax=-8.0)), "a step in a braking is"


def test_a_late_frame_spans_two_cycles():
    w = Wheels(7.0)  # near the slowest judged (G_CONS_VMIN): the braking is 2 % of v a cycle
    for _ in range(10):
        w.cycle(-12.0)
    assert not w.cycle(-12.0, fresh=False)
    assert not w.cycle(-12.0), "the car's two cycles of braking since the last frame"


def test_the_catch_up_after_an_outage_is_no_step():
    from vecu.ecu.runtime.integrity import reprime  # (the ECU coasted: ``cycle``)

    w = Wheels()
    for _ in range(10):
        w.cycle()
    reprime(w.x)
    assert not w.cycle(scale=[1.03] * 4)


def test_a_wheel_locking_over_cycles_is_no_step():
    w = Wheels()
    for _ in range(10):
        w.cycle(-7.0)
    for i in range(6):  # every wheel 0.1 .. 0.6 m/s a cycle more (no ABS)
        w.v -= 0.1 * (i + 1)
        assert not w.cycle(-7.0)


def test_the_pending_goes_when_the_wheels_step_back():
    w = Wheels()
    for _ in range(10):
        w.cycle()
    assert all(w.cycle(scale=[1.03] * 4) for _ in range(20))
    assert not w.cycle(), "stepped back by the whole step"


def test_the_turns_release_it_only_when_they_do_not_see_the_step():
    w = Wheels()
    for _ in range(10):
        w.cycle()
    assert w.cycle(scale=[1.03] * 4)
    w.x[G + I_RHO_T] += speedscale.SCALE_TIME  # the turns judged it since the step ...
    w.x[G + I_RHO] = -0.028  # ... and see it: rho reads minus the wheels' error
    assert all(w.cycle(scale=[1.03] * 4) for _ in range(20))
    w.x[G + I_RHO] = -0.005  # they do not see it (a scale right after all)
    assert not w.cycle(scale=[1.03] * 4)


# --- the multi-body plant ---------------------------------------------------------------------


class Run:
    """One run: per cycle the quality codes, SENSOR_FAULT, C_PENDING and the Vx error."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("sine_with_dwell", mode=MODES[mode], vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_PENDING,))
        self.scale = (c[:, 0] & PEND_SCALE) != 0
        n = self.t.size
        self.evx = np.abs(self.res.est["vx"][:n] - self.res.truth["vx"][:n])


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> tuple[Run, Run]:
    wheels = (SensorFault("wheel_scale", ("FL", "FR", "RL", "RR"), 0.03, ONSET),)
    return Run(request.param), Run(request.param, wheels)


def test_every_wheel_3_percent_off_pends_and_vx_is_not_sent_valid(runs):
    _, rec = runs
    after = rec.t >= ONSET
    first = np.flatnonzero(after & rec.scale)
    assert first.size and rec.t[first[0]] - ONSET < 0.03, "pending from the step's cycle"
    off = after & (rec.evx > 0.3)
    assert off.sum() > 100, "Vx is off (the fault is real)"
    assert rec.scale[off].all(), "pending while Vx is off"
    for qi in (QI_VX, QI_VY, QI_BETA):
        assert (rec.q[off, qi] != Q_VALID).all(), "what rests on the scale is not VALID"
    assert not rec.fault.any(), "pending is no fault"


def test_fault_free_the_scale_never_pends(runs):
    clean, _ = runs
    assert not clean.scale.any()
