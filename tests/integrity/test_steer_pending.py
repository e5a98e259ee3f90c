"""The steering's check on its way to a verdict (ecu/runtime/steering.py, pending.py).

On the multi-body plant (double lane change, vehicle 1, realistic sensors, seed 1), in the
ekf mode (the default) and the paper mode: the steering's sign flipped at 2 s, with the
road-wheel angle at 0.9 deg into the first lane change. The flip is a step no driver makes
(``steps``): held two cycles, then taken; its residual, 2 delta against a limit that
allows for the manoeuvre's dr/dt, passes the limit 0.4 s later. Meanwhile the steering is
*pending* from the step's cycle: Vy, the sideslip, Fy, Fx and the torques are not sent
VALID (what STEER_FAULT lowers, a step less), and no SENSOR_FAULT is set until the
verdict. Before this, in those 0.4 s the ekf's Vy went 1.7 m/s and a wheel's Fy 1100 N
off, sent VALID (seed 0). Fault-free, the steering never pends.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import run_with_quality
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime.iomap import QI_BETA, QI_FX, QI_FY, QI_T, QI_VY
from vecu.ecu.runtime.pending import PEND_STEER
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_PENDING
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0


class Run:
    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = ()):
        run = EmbeddedRun("double_lane_change", mode=MODES[mode], vehicle=1, seed=1,
                          sensors=SensorConfig(faults=faults))  # fmt: skip
        self.res, self.t, self.q, self.fault, c = run_with_quality(run, (C_PENDING,))
        self.steer = (c[:, 0] & PEND_STEER) != 0


@pytest.fixture(scope="module", params=list(MODES))
def runs(request) -> tuple[Run, Run]:
    flipped = (SensorFault("steer_sign", onset=ONSET),)
    return Run(request.param), Run(request.param, flipped)


def test_a_flipped_steering_pends_from_its_step_until_it_is_named(runs):
    _, rec = runs
    named = np.flatnonzero((rec.t >= ONSET) & (rec.fault == 1))
    assert named.size, "the steering is named"
    first = np.flatnonzero((rec.t >= ONSET) & rec.steer)
    assert first.size and rec.t[first[0]] - ONSET < 0.05, "pending from the step's cycle"
    between = (rec.t >= rec.t[first[0]]) & (rec.t < rec.t[named[0]])
    assert rec.t[named[0]] - rec.t[first[0]] > 0.2, "long before the verdict"
    assert rec.steer[between].all(), "pending until it is named"
    assert not rec.fault[between].any(), "pending is no fault"
    for qi in (QI_VY, QI_BETA, *range(QI_FY, QI_FY + 4), *range(QI_FX, QI_FX + 4), QI_T, QI_T + 3):
        assert (rec.q[between, qi] != Q_VALID).all(), "what rests on the steering is not VALID"


def test_fault_free_the_steering_never_pends(runs):
    clean, _ = runs
    assert not clean.steer.any()
