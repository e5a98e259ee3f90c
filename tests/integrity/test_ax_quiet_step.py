"""ax stepping between two quiet cycles (ecu/runtime/steps.py: _quiet_step, STEP_AX_QUIET).

The kernel on a sequence of ax readings: a change beyond STEP_AX_QUIET between two quiet
cycles is an unexplained step of ax (judged a cycle late); the same change inside a ramp (a
brake onset: the cycle after it moves too), after a moving cycle, a smaller one, or a held
cycle is not. On the multi-body plant (a sine with dwell, vehicle 2, realistic sensors, seed
1, ekf mode): an IMU turned by 5 deg at 2 s in the turn steps ax by sin 5 deg x ay, and ax's
check is pending from the cycle after it, with the torques and loads not VALID, before the
mounting-yaw fit holds; fault-free, no step of ax between quiet cycles.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, load_params, new_input, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import steps
from vecu.ecu.runtime.integrity_slots import I_STEP_DZ
from vecu.ecu.runtime.iomap import QI_FZ, QI_T
from vecu.ecu.runtime.pending import PEND_AX
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_PENDING, C_STEPS_PENDING, new_counters
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

G = ob.X_INTEG
ONSET = 2.0


def _steps_of(ax_readings: list[float]) -> list[float]:
    """ax's unexplained step (I_STEP_DZ of ax) after each reading."""
    u, x, c = new_input(), new_state(), new_counters()
    p = load_params("cr_vehicle2").to_array()
    u[ob.AX] = ax_readings[0]
    steps.prime_steps(u, x)
    out = []
    for ax in ax_readings:
        u[ob.AX] = ax
        steps.hold_steps(u, x, p, c)
        out.append(float(x[G + I_STEP_DZ + 1]))
    return out


def test_a_step_between_quiet_cycles_is_unexplained_a_cycle_late():
    quiet = [0.15] * 5
    seen = _steps_of(quiet + [0.6] * 5)  # 0.45 m/s^2 in one cycle, flat after
    assert seen[5] == 0.0, "not in its own cycle: the next one must be quiet too"
    assert seen[6] == pytest.approx(0.45), "seen the cycle after"


@pytest.mark.parametrize(
    ("tail", "why"),
    [
        ([0.6, 1.0, 1.4, 1.8], "a ramp: the cycle after moves too (a brake onset)"),
        ([0.35] * 4, "0.2 m/s^2: below STEP_AX_QUIET"),
    ],
)
def test_no_step_in_a_ramp_or_below_the_limit(tail, why):
    assert all(s == 0.0 for s in _steps_of([0.15] * 5 + tail)), why


def test_no_step_after_a_moving_cycle():
    assert all(s == 0.0 for s in _steps_of([0.15] * 4 + [0.3, 0.75, 0.75, 0.75]))


class Run:
    def __init__(self, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("sine_with_dwell", mode=MODE_EKF, vehicle=2, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        counters = (C_PENDING, C_STEPS_PENDING)
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, counters)
        self.ax = (c[:, 0] & PEND_AX) != 0
        self.steps = c[:, 1]


@pytest.fixture(scope="module")
def runs() -> tuple[Run, Run]:
    return Run(), Run((SensorFault("imu_yaw", size=5.0, onset=ONSET),))


def test_an_imu_turned_in_a_turn_pends_from_the_cycle_after(runs):
    _, rec = runs
    window = (rec.t >= ONSET + 0.015) & (rec.t < ONSET + 0.3)
    assert rec.ax[window].all(), "ax pending from the step's next cycle on"
    for qi in (*range(QI_T, QI_T + 4), *range(QI_FZ, QI_FZ + 4)):
        assert (rec.q[window, qi] != Q_VALID).all(), "the torques and loads not VALID"


def test_fault_free_no_quiet_step_of_ax(runs):
    clean, _ = runs
    assert clean.steps[-1] == 0, "no unexplained step of ay's residual, ax or the gyro"
    assert not np.any(clean.ax[clean.t >= 1.0] & (clean.steps[clean.t >= 1.0] > 0))
