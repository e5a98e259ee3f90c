"""CONVERGED means something on real noise: set soon after the start on the realistic sensors,
kept while the observer is right, dropped when its state is knocked off and kept down while it
is off, set again only once it is right again and then kept.

What it guards: the flag of ``ecu.observer.uio`` (paper mode: the filtered innovation below
``conv_tol`` for ``conv_time``) and of ``ecu.observer.ekf`` (ekf mode: every low-passed NIS
consistent for ``conv_time``), as ``ecu.runtime.publish`` sends it. Each claim is every cycle
of its window, not a share of them: one cycle of a wrong flag fails. Figures measured on the
multi-body plant, vehicle 2, realistic sensors, seed 0 (lockstep: the same every run).
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER, load_params
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_slots import KVX, XK
from vecu.ecu.runtime import slots as rs
from vecu.tools.rig.embedded import EmbeddedRun

KICK_T = 2.0  # [s]
DT = 0.01  # [s] one ECU cycle
CONV_TIME = load_params("cr_vehicle2").conv_time  # [s] the flag's hold (0.3 s)
# [s] from the kick to the flag's drop: the innovation is seen at once (paper: the next
# cycle, measured 0.01 s); the ekf's NIS is low-passed (tau 0.5 s): measured 0.11 s
DETECT_S = 0.2
# [s] from the kick to the flag set again: measured 0.34 s (paper: T^ is pulled in within
# 0.05 s, then CONV_TIME) and 1.64 s (ekf: Vx 3 m/s off is pulled in by the tire model's
# slips in about 1 s, then the NIS low-pass and CONV_TIME)
BACK_S = 2.2
KICK = {MODE_PAPER: 400.0, MODE_EKF: 3.0}  # [N m] on T^, [m/s] on Vx
# the knocked estimate's error in every cycle the flag is set after the kick, up to the braking
# at 4 s: measured paper 65 N m (its torque error on this plant before the kick: 50 N m),
# ekf 0.008 m/s (before: 0.013); a quarter of the kick, a tenth
RIGHT = {MODE_PAPER: 100.0, MODE_EKF: 0.3}


def _kick(mode: int, x: np.ndarray) -> None:
    """Knock the observer's state off: 3 m/s in Vx (ekf) or 400 N m on T^ (paper)."""
    if mode == MODE_EKF:
        x[XK + KVX] += KICK[mode]
    else:
        x[S.T : S.T + 4] += KICK[mode]


def _error(mode: int, res) -> np.ndarray:
    """Per cycle: the knocked estimate as sent minus the truth it is scored against."""
    if mode == MODE_EKF:
        return np.abs(res.est["vx"] - res.truth["vx"])
    return np.max(
        [
            np.abs(res.est[f"torque_{w}"] - res.truth[f"torque_{w}"])
            for w in ("FL", "FR", "RL", "RR")
        ],
        axis=0,
    )


def _runs(c: np.ndarray) -> list[tuple[int, int, int]]:
    """(first cycle, last cycle, value) of each run of equal values."""
    edges = np.flatnonzero(np.diff(c)) + 1
    return [(int(s[0]), int(s[-1]), int(c[s[0]])) for s in np.split(np.arange(c.size), edges)]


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
    res = run.run()
    c = np.array(conv)
    t = np.arange(len(c)) * DT
    err = _error(mode, res)  # err[i]: the estimate sent in cycle i (the last one has none)
    c, t = c[: err.size], t[: err.size]
    kick = round(KICK_T / DT)
    print("CONVERGED runs [s]:", [(t[a], t[b], v) for a, b, v in _runs(c)])
    first = int(np.argmax(c == 1))
    # within 1 s of the start on realistic sensors, but not before the innovation has been
    # small for CONV_TIME since the observer's first cycle (measured 0.30 s in both modes)
    assert c.any() and CONV_TIME - DT <= t[first] < 1.0, t[first]
    assert c[first:kick].all(), "and it stays so, every cycle, while the observer is right"
    drop = kick + int(np.argmax(c[kick:] == 0))
    assert not c[kick:].all() and t[drop] - KICK_T <= DETECT_S, "knocked off, it must say so"
    back = drop + int(np.argmax(c[drop:] == 1))
    assert c[back] == 1, "and converge again"
    # down for at least its hold after the drop, every cycle: the innovation was large
    assert t[back] - t[drop] >= CONV_TIME, (t[drop], t[back])
    assert t[back] - KICK_T <= BACK_S, f"set again {t[back] - KICK_T:.2f} s after the kick"
    assert c[back:].all(), "and kept, every cycle, to the end"
    # whenever it is set after the drop, the knocked estimate is right (before the braking)
    after = np.arange(err.size) >= drop
    before_braking = t < 4.0
    judged = after & before_braking & (c == 1)
    assert judged.any()
    worst = float(np.nanmax(err[judged]))
    normal = float(np.nanmax(err[first:kick]))
    print(f"worst error while CONVERGED after the kick: {worst:.4g}, before it {normal:.4g}")
    assert worst <= RIGHT[mode], worst
    # while it is off by more than a third of the kick (past the detection), it says so
    off = (np.arange(err.size) > kick + DETECT_S / DT) & (err > KICK[mode] / 3)
    assert not c[off].any(), t[off & (c == 1)][:5]
