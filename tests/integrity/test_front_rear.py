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

from tests.integrity.runs import held_speed, record
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer.ekf_slots import A_OUT, XAUX
from vecu.ecu.observer.params import P_ER
from vecu.ecu.runtime.crosscheck import XF_AXLES
from vecu.ecu.runtime.iomap import O_Q, O_WS_FAULT, QI_VX, QUALITY_ORDER
from vecu.ecu.runtime.quality import Q_INVALID, Q_VALID, WS_INCONSISTENT
from vecu.ecu.runtime.slots import C_AXLE_FLAG, C_XFLAGS, DEFAULTS, G_FR_LIMIT
from vecu.plant.scenarios import LateralProgram, Scenario
from vecu.plant.sensors.config import PRESETS
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.bench.valid_metrics import estimate_key
from vecu.tools.rig.embedded import EmbeddedRun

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


STEP_AT = 2.0  # [s] the rear axle's scale steps here, in steady straight driving


def _straight() -> Scenario:
    return held_speed(
        "straight_held", "70 km/h held, straight", 19.4444, 3.0,
        LateralProgram(mode="swa", points=((0.0, 0.0),)),
    )  # fmt: skip


def _worst_valid(res, names: tuple[str, ...], after: float) -> float:
    """The largest |estimate - truth| of ``names`` sent VALID from ``after`` on."""
    worst = 0.0
    late = res.t >= after
    for name in names:
        j = QUALITY_ORDER.index(name)
        err = np.abs(res.est[estimate_key(name)] - res.truth[estimate_key(name)])
        ok = late & (res.quality[:, j] == Q_VALID)
        worst = max(worst, float(err[ok].max()) if ok.any() else 0.0)
    return worst


@pytest.mark.parametrize("mode", [MODE_EKF, MODE_PAPER])
def test_a_step_of_an_axle_is_out_in_its_own_cycle(mode: int):
    """Both rear wheels 3 % fast from one sample on (a wrong tire size fitted, a tooth count):
    the axles' disagreement jumps beyond the fast stage's limit at once; the rear axle is out
    of the filter in that cycle, before any torque or force took it (the slow stage alone took
    0.14 s: torques 290 N m off sent VALID)."""
    sensors = dataclasses.replace(
        PRESETS["realistic"](),
        faults=(SensorFault("wheel_scale", wheels=("RL", "RR"), size=0.03, onset=STEP_AT),),
    )
    run = EmbeddedRun(_straight(), mode=mode, sensors=sensors)
    rows = record(run, lambda r: (int(r.ecu.c[C_AXLE_FLAG + 1]), int(r.ecu.x[XAUX + A_OUT])))
    res = run.run()
    t = np.array([a for a, _ in rows])
    rear = np.array([b[0] for _, b in rows])
    first = t[np.flatnonzero(rear)[0]]
    assert STEP_AT <= first <= STEP_AT + 0.011, f"the rear axle out at {first} s"
    if mode == MODE_EKF:
        out = np.array([b[1] for _, b in rows])
        k = int(np.flatnonzero(t == first)[0])
        assert out[k] & 0b1100 == 0b1100, "both rear wheels out of the filter in that cycle"
    torques = tuple(f"T_{w}" for w in WHEELS)
    forces = tuple(f"FX_{w}" for w in WHEELS)
    base_t = _worst_valid(res, torques, 1.0)  # fault-free part of the same run, for scale
    assert _worst_valid(res, torques, STEP_AT) < max(60.0, 2.0 * base_t)
    assert _worst_valid(res, forces, STEP_AT) < 300.0
    assert _worst_valid(res, ("VX",), STEP_AT) < 0.06
