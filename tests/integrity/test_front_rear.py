"""The axles' front/rear check (``ecu.runtime.frontrear``) with one wheel taken out by the
left/right check, in a tight mild turn on the multi-body plant (vehicle 2, realistic sensors).

Guards: an axle whose wheel was flagged is judged from its other wheel carried across half the
track (ISO: a left wheel turns E r slower than the axle's middle, a right one E r faster), so a
single mis-scaled wheel, left or right, front or rear, is that wheel's fault alone: no axle is
taken out, the axles are not said to disagree, and Vx stays sent. The turn is chosen so that
half the track's yaw-rate term, E r / v (~1.7 %), is twice the check's limit (G_FR_LIMIT).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ecu.observer import MODE_EKF
from ecu.observer.params import P_ER
from ecu.runtime.crosscheck import XF_AXLES
from ecu.runtime.iomap import O_Q, O_WS_FAULT, QI_VX
from ecu.runtime.quality import Q_INVALID, WS_INCONSISTENT
from ecu.runtime.slots import C_AXLE_FLAG, C_XFLAGS, DEFAULTS, G_FR_LIMIT
from plant.scenarios import LateralProgram, Scenario
from plant.sensors.config import PRESETS
from plant.sensors.faults import SensorFault
from tests.integrity.runs import held_speed, record
from tools.embedded import EmbeddedRun

WHEELS = ("FL", "FR", "RL", "RR")
V = 12.0  # [m/s]
RADIUS = 40.0  # [m]: ay 3.6 m/s^2 (mild driving, under 5), yaw rate 0.3 rad/s
ONSET = 2.5  # [s] the turn is steady from 2 s
END = 4.5  # [s]


def _tight_turn() -> Scenario:
    return held_speed(
        "tight_mild_turn",
        "12 m/s held, into a 40 m radius from 1 s to 2 s, held",
        V,
        END,
        LateralProgram(mode="curvature", points=((0.0, 0.0), (1.0, 0.0), (2.0, 1.0 / RADIUS))),
    )


def _state(run: EmbeddedRun):
    e = run.ecu
    v, io = e.outputs.values, e.io
    return (
        [v[io[O_WS_FAULT + k]] for k in range(4)],
        int(e.c[C_AXLE_FLAG]) + int(e.c[C_AXLE_FLAG + 1]),
        int(e.c[C_XFLAGS]) & XF_AXLES,
        v[io[O_Q + QI_VX]],
    )


@pytest.mark.parametrize("bad", ["FL", "RL", "RR"])
def test_one_flagged_wheel_in_a_tight_turn_is_no_axles_fault(bad: str):
    sensors = dataclasses.replace(
        PRESETS["realistic"](),
        faults=(SensorFault("wheel_scale", wheels=(bad,), size=0.03, onset=ONSET),),
    )
    run = EmbeddedRun(_tight_turn(), mode=MODE_EKF, sensors=sensors, truth=False)
    assert run.ecu.p[P_ER] * (V / RADIUS) / V > 2.0 * DEFAULTS[G_FR_LIMIT]
    rows = record(run, _state)
    run.run()
    t = np.array([a for a, _ in rows])
    ws = np.array([b[0] for _, b in rows])
    axles = np.array([b[1] for _, b in rows])
    disagree = np.array([b[2] for _, b in rows])
    vx_q = np.array([b[3] for _, b in rows])
    k = WHEELS.index(bad)
    hit = np.flatnonzero((t >= ONSET) & (ws[:, k] == WS_INCONSISTENT))
    assert hit.size, f"the mis-scaled {bad} is flagged by the left/right check"
    after = t >= t[hit[0]]
    assert after.sum() > 100, "flagged early enough to judge the rest of the turn"
    assert not axles[after].any(), f"an axle taken out for {bad} alone"
    assert not disagree[after].any(), f"front and rear said to disagree for {bad} alone"
    others = [j for j in range(4) if j != k]
    assert not ws[after][:, others].any(), f"another wheel blamed for {bad}"
    assert not (vx_q[after] == Q_INVALID).any(), "Vx sent INVALID for one wheel"
