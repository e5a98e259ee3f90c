"""An ax offset that makes an axle disagree is blamed on ax, not a wheel (runtime/integrity.py).

On the multi-body plant (paper's braking in turn, vehicle 2, realistic sensors), in the ekf
mode (the default) and the paper mode: ax reads 1 m/s^2 high from 2 s, in the turn. The
expected slips rest on ax (the axles' shares of M ax over each wheel's load): the inner rear
wheel's expected slip moved 0.75 % off its partner's, and the left/right consistency blamed
RL (its torque and forces INVALID, the wrong sensor named), while ax itself stayed in,
under its 1.5 m/s^2 limit (a grade), and sent Fx 500 N off VALID through the braking. Now
the slips are also taken with ax the wheels' own dv/dt (plus the offset learnt straight):
the axle agrees with those, so no wheel is flagged and ax is named (ACCEL_FAULT) and kept
out through the braking that follows (its usual clearing, half of its 1.5-2 m/s^2 limit,
would let the offset back in at the first speed change).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.test_crosscheck import MODES, ONSET, Rec
from vecu.ecu.runtime.iomap import QI_FX, QI_T
from vecu.ecu.runtime.quality import Q_VALID
from vecu.plant.sensors.faults import SensorFault


@pytest.mark.parametrize("mode", MODES)
def test_an_ax_offset_in_a_turn_is_named_on_ax_and_kept_out_through_the_braking(mode):
    rec = Rec(mode, (SensorFault("ax_offset", size=1.0, onset=ONSET),), duration=6.0)
    assert not (rec.ws != 0).any(), f"a wheel was blamed: {np.unique(rec.ws)}"
    named = np.flatnonzero((rec.t >= ONSET) & (rec.accel == 1))
    assert named.size and rec.t[named[0]] - ONSET < 1.5, "ax is named within 1.5 s"
    after = rec.t >= rec.t[named[0]]
    assert (rec.accel[after] == 1).all(), "ax came back in with its offset (the braking at 4 s)"
    for k in range(4):
        for base in (QI_FX, QI_T):
            assert not (rec.q[after, base + k] == Q_VALID).any(), "Fx or torque VALID, ax out"
