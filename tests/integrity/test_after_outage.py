"""The monitors after an outage (``ecu.runtime.cycle``: ``integrity.reprime``), on the multi-body
plant (vehicle 2, realistic sensors), both modes.

Guards: after cycles without the observer, the monitors' previous-cycle states (the gyro's last
sample, the last ay, ax and steering taken, the speeds' derivative, the speed reference) start
again from the inputs of the first cycle back. What changed while the frames were lost is the
car's manoeuvre, not a spike or a step of a sensor: a turn-in during a wheel-speed outage
(a step steer of 30 deg of steering wheel at 80 km/h: ay 0 -> ~6 m/s^2, yaw rate 0 -> ~0.27
rad/s while the frames were lost) is taken as it is when they return.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import held_speed, record
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_STEER_RATIO
from vecu.ecu.runtime.crosscheck import XF_GYRO_SPIKE
from vecu.ecu.runtime.iomap import O_Q, QI_R, QI_VY
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_HELD, C_XFLAGS
from vecu.plant.scenarios import LateralProgram, Scenario
from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
T0, T1 = 0.95, 1.6  # [s] both wheel-speed frames lost (the steering step is at 1 s)
END = 2.8  # [s]
V = 22.2222  # [m/s] 80 km/h


def _step_steer() -> Scenario:
    return held_speed(
        "step_steer_30",
        "80 km/h held, 30 deg steering-wheel step to the left at 1 s",
        V,
        END,
        LateralProgram(mode="swa", points=((0.0, 0.0), (1.0, 0.0), (1.1, 30.0))),
    )


@pytest.mark.parametrize("mode", MODES)
def test_a_turn_in_during_an_outage_is_no_spike_nor_step(mode: str):
    run = EmbeddedRun(
        _step_steer(),
        mode=MODES[mode],
        truth=False,
        bus_wrapper=bus_wrapper(f"drop:ids=0xA0/0xA1,start={T0},stop={T1}"),
    )

    def state(r: EmbeddedRun):
        e = r.ecu
        v, io = e.outputs.values, e.io
        return (
            float(e.u[ob.YAW_RATE]),
            float(e.u[ob.AY]),
            float(e.u[ob.DELTA]),
            int(e.c[C_XFLAGS]) & XF_GYRO_SPIKE,
            int(e.c[C_HELD]),
            v[io[O_Q + QI_R]],
            v[io[O_Q + QI_VY]],
        )

    rows = record(run, state)
    res = run.run()
    assert res.counters["resyncs"] == 1, "the outage froze the observer"
    t = np.array([a for a, _ in rows])
    yaw = np.array([b[0] for _, b in rows])
    ay = np.array([b[1] for _, b in rows])
    delta = np.array([b[2] for _, b in rows])
    i0, i1 = np.flatnonzero(t < T0)[-1], np.flatnonzero(t >= T1 + 0.05)[0]
    back = t >= T1 + 0.05
    # while the frames were lost the manoeuvre moved the gyro, ay and the steering beyond the
    # jumps of a spike (G_GYRO_JUMP 0.2 rad/s) and of a step (2 m/s^2, 15 deg of wheel)
    assert abs(yaw[i1] - yaw[i0]) > 0.25 and abs(ay[i1] - ay[i0]) > 4.0
    assert abs(delta[i1] - delta[i0]) * run.ecu.p[P_STEER_RATIO] > 0.4
    assert res.counters["gyro_spikes"] == 0, "the new yaw rate taken as a gyro spike"
    assert res.counters["input_steps"] == 0, "the new ay / steering held as a sensor's step"
    spike = np.array([b[3] for _, b in rows])[back]
    held = np.array([b[4] for _, b in rows])[back]
    assert not spike.any() and not held.any()
    q_r = np.array([b[5] for _, b in rows])
    q_vy = np.array([b[6] for _, b in rows])
    late = t > T1 + 0.5  # (the recovery cycles and the filter's settling past)
    assert (q_r[late] == Q_VALID).mean() > 0.9, "the yaw rate sent VALID again"
    assert (q_vy[late] == Q_VALID).mean() > 0.5
