"""An ay offset that arises in a turn is named in the steady part of it (ecu/runtime/aysteady.py).

On the multi-body plant (paper's braking in turn, vehicle 2, realistic sensors), in the ekf
mode (the default) and the paper mode. The ay check's transient allowance (0.15 |ay| plus
v |dr/dt|) let a 1 m/s^2 offset through in a turn: the ekf sent Fy 550 N and Fz 330 N off
VALID and nothing was flagged. In a steady turn ay = (1 + g k_roll) r v: an offset of 1
m/s^2 arising while the turn is steady is named ACCEL_FAULT within AYS_TIME plus a few
cycles, and ay is out (Fy and Fz no longer VALID). An offset a road's bank could make (0.4
m/s^2: a 4 % superelevation) is not named. The kernel's timing and hysteresis are checked
directly.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.test_crosscheck import MODES, Rec
from vecu.ecu.runtime import aysteady as A
from vecu.ecu.runtime.iomap import QI_FY, QI_FZ
from vecu.ecu.runtime.quality import Q_VALID
from vecu.plant.sensors.faults import SensorFault

STEADY_ONSET = 3.4  # [s] the braking in turn's yaw rate is steady from ~3.2 s to the brake


@pytest.mark.parametrize("mode", MODES)
def test_an_ay_offset_arising_in_a_steady_turn_is_named_and_taken_out(mode):
    rec = Rec(mode, (SensorFault("ay_offset", size=1.0, onset=STEADY_ONSET),), duration=5.0)
    named = np.flatnonzero((rec.t >= STEADY_ONSET) & (rec.accel == 1))
    assert named.size, "a 1 m/s^2 ay offset in a steady turn was never named"
    late = rec.t[named[0]] - STEADY_ONSET
    assert late < A.AYS_TIME + 0.2, f"named {late:.2f} s after the onset"
    after = rec.t >= rec.t[named[0]]
    for k in range(4):
        assert not (rec.q[after, QI_FY + k] == Q_VALID).any(), "Fy sent VALID with ay out"
        assert not (rec.q[after, QI_FZ + k] == Q_VALID).any(), "Fz sent VALID with ay out"


def test_an_offset_a_banked_road_reads_is_not_named():
    rec = Rec("ekf", (SensorFault("ay_offset", size=0.4, onset=STEADY_ONSET),), duration=5.0)
    assert not rec.accel.any(), "an ay 0.4 m/s^2 off (a 4 % bank) was named"


def _states() -> np.ndarray:
    return np.zeros(A.I_AYS_BAD + 1)


def _feed(x, residual: float, seconds: float, steady: bool = True, rv: float = 4.0) -> bool:
    bad = False
    for _ in range(round(seconds / A.DT)):
        bad = A.ay_steady(x, 0, residual, rv, steady, 9.81)
    return bad


def test_the_kernel_judges_after_a_steady_while_and_clears_on_evidence_only():
    lim = A.AYS_FLOOR + A.AYS_REL * 4.0
    x = _states()
    assert not _feed(x, 1.2 * lim, A.AYS_TIME - 0.05), "judged before AYS_TIME of steady turn"
    assert _feed(x, 1.2 * lim, 0.1), "beyond the limit after AYS_TIME: named"
    assert _feed(x, 0.0, 2.0, steady=False), "out of a steady turn the flag holds (no evidence)"
    assert x[A.I_AYS_T] == 0.0, "a turn that is not steady restarts the steady time"
    assert _feed(x, 0.7 * lim, 1.0), "between half the limit and the limit: still out"
    x = _states()
    _feed(x, 1.2 * lim, 1.0)
    assert not _feed(x, 0.3 * lim, 1.5), "below half the limit in a steady turn: cleared"
    x = _states()
    assert not _feed(x, 0.9 * lim, 2.0), "below the limit: never named"
    assert not _feed(x, 5.0, 2.0, rv=0.7 * 9.81), "beyond AYS_MAX_G of r v: not judged"
