"""The settling period after an input is taken out (``ecu.runtime.integrity``: G_SETTLE_CYCLES;
``ecu.runtime.quality``: "settling ... every estimate but FZ DEGRADED"), both modes, on the
multi-body plant (vehicle 2, realistic sensors, straight at 20 m/s).

An input found wrong fed the estimates until it was found: for the settling period every
estimate but the loads is sent no better than DEGRADED, also those the wheel's own rules leave
VALID (the yaw rate and angle, the other wheels' lateral forces); after it, those are VALID
again while the wheel itself stays out, and the other wheels' torques and Fx stay DEGRADED
(three wheels: the brake and drive pattern with one wheel less, ``quality``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.integrity.runs import record, straight_pedal
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime.iomap import (
    N_QUALITY,
    O_Q,
    O_WS_FAULT,
    QI_FX,
    QI_FY,
    QI_FZ,
    QI_R,
    QI_T,
    QI_YAW,
)
from vecu.ecu.runtime.quality import Q_DEGRADED, Q_VALID, WS_INCONSISTENT
from vecu.ecu.runtime.slots import DEFAULTS, G_SETTLE_CYCLES
from vecu.plant.sensors.config import PRESETS
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
RR = 3
ONSET = 2.0  # [s]
SETTLE = int(DEFAULTS[G_SETTLE_CYCLES])  # [cycles] the stated settling period


@pytest.mark.parametrize("mode", MODES)
def test_every_estimate_but_the_loads_settles_after_a_wheel_is_taken_out(mode: str):
    sensors = dataclasses.replace(
        PRESETS["realistic"](),
        faults=(SensorFault("wheel_scale", wheels=("RR",), size=0.03, onset=ONSET),),
    )
    run = EmbeddedRun(straight_pedal(20.0, 99.0, 4.0), mode=MODES[mode], sensors=sensors,
                      truth=False)  # fmt: skip

    def state(r: EmbeddedRun):
        v, io = r.ecu.outputs.values, r.ecu.io
        return np.array([v[io[O_Q + i]] for i in range(N_QUALITY)]), v[io[O_WS_FAULT + RR]]

    rows = record(run, state)
    run.run()
    t = np.array([a for a, _ in rows])
    q = np.array([b[0] for _, b in rows])
    ws = np.array([b[1] for _, b in rows])
    assert (q[(t > 1.0) & (t < ONSET)] == Q_VALID).all(), "fault-free: every estimate VALID"
    out = np.flatnonzero((t >= ONSET) & (ws == WS_INCONSISTENT))
    assert out.size and t[out[0]] < ONSET + 0.5, "the mis-scaled wheel is taken out"
    i0 = out[0]
    assert (ws[i0:] == WS_INCONSISTENT).all(), "and stays out"
    settling = q[i0 : i0 + SETTLE - 1, :QI_FZ]
    assert (settling != Q_VALID).all(), "an estimate sent VALID while the others settle"
    late = q[i0 + SETTLE + 10 :]
    assert late.shape[0] > 50
    others = [QI_R, QI_YAW, *(QI_FY + k for k in range(3))]
    assert (late[:, others] == Q_VALID).all(), "after settling they are VALID again"
    three = [b + k for b in (QI_T, QI_FX) for k in range(3)]
    assert (late[:, three] == Q_DEGRADED).all(), "the others' Fx and torques: three wheels"
    assert (late[:, [QI_T + RR, QI_FX + RR, QI_FY + RR]] != Q_VALID).all(), "RR stays out"
