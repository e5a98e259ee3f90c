"""CONVERGED means something on real noise: set soon after the start on the realistic sensors,
kept while the observer is right, dropped when its state is knocked off, set again after."""

from __future__ import annotations

import numpy as np
import pytest

from ecu.observer import MODE_EKF, MODE_PAPER
from ecu.observer import slots as S
from ecu.observer.ekf_slots import KVX, XK
from ecu.runtime import slots as rs
from tools.embedded import EmbeddedRun

KICK_T = 2.0  # [s]


def _kick(mode: int, x: np.ndarray) -> None:
    """Knock the observer's state off: 3 m/s in Vx (ekf) or 400 N m on T^ (paper)."""
    if mode == MODE_EKF:
        x[XK + KVX] += 3.0
    else:
        x[S.T : S.T + 4] += 400.0


@pytest.mark.parametrize("mode", [MODE_PAPER, MODE_EKF], ids=["paper", "ekf"])
def test_converged_on_realistic_noise_and_dropped_when_knocked_off(mode):
    run = EmbeddedRun("paper_braking_in_turn", mode=mode, truth=False, duration=4.5)
    conv, inner = [], run.cycle

    def cycle(k: int, t_ns: int) -> None:
        if abs(t_ns * 1e-9 - KICK_T) < 1e-6:
            _kick(mode, run.ecu.x)
        inner(k, t_ns)
        conv.append(run.ecu.c[rs.C_CONVERGED])

    run.cycle = cycle
    run.run()
    c, t = np.array(conv), np.arange(len(conv)) * 0.01
    first = t[np.argmax(c == 1)]
    assert c.any() and first < 1.0, "converged within 1 s of the start on realistic sensors"
    assert c[(t > first) & (t < KICK_T)].mean() > 0.95  # and it stays so while right
    after = (t >= KICK_T) & (t < KICK_T + 0.3)
    assert not c[after].all(), "knocked off, it must say so"
    # (the ekf mode: Vx 3 m/s off is pulled in by the tire model's slips, about 1.6 s with
    # cr_vehicle2 as identified with ramp_steer in the training set, 1.3 s before)
    assert c[t > KICK_T + 2.0].mean() > 0.9, "and converge again"
