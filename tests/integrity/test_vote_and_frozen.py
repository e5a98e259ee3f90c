"""Two out of three for the gyro, a frozen wheel named at once, and the three-wheel mode's
quality, on the multi-body plant in the ekf mode (the default) and the paper mode.

Guards ``gyrovote.outvoted`` (the gyro against the wheels' yaw rate and ay), the gyro flag
that clears only in mild driving, ``frozenwheel.frozen_wheels`` and its freshness rule, and the
quality rule that a wheel out leaves no other wheel's Fx or torque VALID (``quality``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.integrity.test_crosscheck import MODES, ONSET, Rec
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import N_P, P_RR
from vecu.ecu.runtime.frozenwheel import FROZEN_W_DRIFT, frozen_wheels
from vecu.ecu.runtime.iomap import QI_FX, QI_R, QI_T, QI_VX
from vecu.ecu.runtime.quality import Q_INVALID, Q_VALID, WS_INCONSISTENT
from vecu.ecu.runtime.slots import C_AGE, IN_WSF, IN_WSR, new_counters
from vecu.plant.sensors.faults import SensorFault

FL = 0


@pytest.mark.parametrize("mode", MODES)
def test_a_gyro_offset_in_a_braking_turn_is_outvoted_and_stays_out(mode):
    """5 deg/s from 2 s in the turn, vehicle 1. ay agrees with the wheels' yaw rate, both
    against the gyro: the gyro is out within 0.8 s. Before, ay was blamed after 1.2 s, the gyro
    only after 3.1 s, and its flag cleared at the brake onset, where the slip allowance of the
    limit grew beyond the offset: the yaw rate went out VALID 0.09 rad/s off."""
    rec = Rec(mode, (SensorFault("gyro_offset", size=math.radians(5.0), onset=ONSET),),
              vehicle=1, duration=6.0)  # fmt: skip
    found = np.flatnonzero((rec.t >= ONSET) & (rec.gyro >= 2))
    assert found.size, "the gyro offset was never named"
    t_found = rec.t[found[0]]
    assert t_found - ONSET < 0.8, f"named after {t_found - ONSET:.2f} s"
    before = (rec.t >= ONSET) & (rec.t <= t_found)
    assert not rec.accel[before].any(), "ay was blamed for the gyro's offset"
    after = rec.t >= t_found
    assert (rec.gyro[after] >= 2).all(), "the gyro's flag cleared (the brake onset is at 4 s)"
    assert not (rec.q[after, QI_R] == Q_VALID).any(), "the offset yaw rate was sent VALID"
    assert not (rec.ws != 0).any(), "a gyro fault must not be blamed on the wheels"


@pytest.fixture(scope="module", params=list(MODES))
def stuck(request) -> tuple[str, Rec, Rec]:
    mode = request.param
    fault = (SensorFault("wheel_stuck", wheels=("FL",), onset=ONSET),)
    kw = {"vehicle": 1, "scenario": "sine_with_dwell", "duration": 5.0}
    return mode, Rec(mode, fault, **kw), Rec(mode, **kw)


def test_a_stuck_wheel_is_named_as_soon_as_the_speed_moves(stuck):
    """FL frozen at 2 s in the sine with dwell, vehicle 1 (coasting: the speed falls): named
    within 0.3 s; the left/right check alone took 1.0 s, Vx 0.22 m/s and Vy 0.35 m/s off sent
    VALID meanwhile."""
    _mode, rec, clean = stuck
    hit = np.flatnonzero((rec.t >= ONSET) & (rec.ws[:, FL] == WS_INCONSISTENT))
    assert hit.size and rec.t[hit[0]] - ONSET < 0.3, "the stuck wheel was not named in time"
    after = rec.t >= rec.t[hit[0]]
    assert (rec.q[after, QI_FX + FL] == Q_INVALID).all()
    vx_bound = 1.5 * clean.valid_max("vx", QI_VX) + 0.01
    assert rec.valid_max("vx", QI_VX) <= vx_bound, "Vx sent VALID off the stuck wheel"


def test_with_a_wheel_out_no_other_wheels_fx_or_torque_is_valid(stuck):
    """Three wheels: the others' Fx and torques rest on the brake pattern with a wheel less."""
    _mode, rec, _clean = stuck
    out = rec.ws[:, FL] == WS_INCONSISTENT
    assert out.sum() > 100
    for k in (1, 2, 3):
        assert not (rec.q[out, QI_FX + k] == Q_VALID).any(), f"Fx of wheel {k} sent VALID"
        assert not (rec.q[out, QI_T + k] == Q_VALID).any(), f"torque of wheel {k} sent VALID"


def _frozen_run(front_fresh: bool, yaw_transient: bool = False) -> list[int]:
    """FL reads 50 rad/s throughout; the other wheels slow by 0.01 rad/s (one LSB) a cycle,
    or (``yaw_transient``) the right wheels speed up while RL stands still like FL."""
    x = np.zeros(ob.N_X)
    u = np.zeros(ob.N_U)
    p = np.zeros(N_P)
    p[P_RR : P_RR + 4] = 0.3
    c = new_counters()
    bits = []
    for k in range(40):
        if yaw_transient:
            u[ob.OMEGA : ob.OMEGA + 4] = (50.0, 50.0 + 0.01 * k, 50.0, 50.0 + 0.01 * k)
        else:
            u[ob.OMEGA : ob.OMEGA + 4] = 50.0 - 0.01 * k
        u[ob.OMEGA + FL] = 50.0
        c[C_AGE + IN_WSF] = 0 if front_fresh else k + 1  # no new front frame: u held
        c[C_AGE + IN_WSR] = 0
        bits.append(int(frozen_wheels(u, x, p, c)))
    return bits


def test_a_frozen_reading_is_named_once_the_others_moved_and_only_on_fresh_frames():
    bits = _frozen_run(front_fresh=True)
    named = [k for k, b in enumerate(bits) if b & 1]
    # each other wheel moves 3 mm/s a cycle: beyond FROZEN_W_DRIFT after ~10 cycles
    drift_cycles = math.ceil(FROZEN_W_DRIFT / (0.01 * 0.3))
    assert named and drift_cycles <= named[0] <= drift_cycles + 1
    assert not any(b & ~1 for b in bits), "a moving wheel was called frozen"
    assert not any(_frozen_run(front_fresh=False)), "a held input (no new frame) is no freeze"
    # noise-free sensors in a ramp steer: FL and RL stand still, the right side speeds up
    assert not any(b & 1 for b in _frozen_run(True, yaw_transient=True)), "a yaw transient"
