"""The ECU judges its forces against the laws they obey (``ecu.runtime.consistency``, issue 22
part 3): sum Fx = M ax, sum Fy = M ay, sum Fz = M g, over 1 s; beyond the limit the estimates
resting on that law are DEGRADED, with EST_QUALITY.SUM_F*_FAULT as the reason.

On the multi-body plant (vehicle 1, sine with dwell, realistic sensors) the paper mode's lateral
forces miss M ay by up to 0.17 g RMS (its Vy is 0.5 m/s off there): flagged, and its Fy, Vy and
sideslip not VALID while flagged. The ekf mode, which fuses M ay into its forces, is never
flagged on the same run.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vecu.ecu.observer import MODE_NAMES, load_params
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_K_PRESENT, P_KS_ROLL_GRAD
from vecu.ecu.observer.params import P_G, P_M, P_RR
from vecu.ecu.runtime import consistency as cs
from vecu.ecu.runtime import iomap as io
from vecu.ecu.runtime.slots import C_SUM_FAULT, new_counters
from vecu.plant.scenarios import load
from vecu.tools.rig.embedded import EmbeddedRun


def _run(mode: str):
    sc = dataclasses.replace(load("sine_with_dwell"), vehicle=1)
    run = EmbeddedRun(sc, mode=MODE_NAMES.index(mode), sensors="realistic", bus="lockstep")
    c, inner, bits = run.ecu.c, run.cycle, []

    def cycle(k, t):
        inner(k, t)
        bits.append(int(c[C_SUM_FAULT]))

    run.cycle = cycle
    res = run.run()
    return res, np.asarray(bits)[: res.t.size]


@pytest.mark.parametrize("mode", ["paper", "ekf"])
def test_lateral_forces_off_m_ay_are_not_sent_valid(mode):
    res, bits = _run(mode)
    fy = (bits & cs.SUM_FY) != 0
    if mode == "ekf":
        assert not bits.any(), f"ekf flagged on {np.count_nonzero(bits)} cycles"
        return
    assert fy.sum() >= 20, "the paper mode's lateral forces were never found off M ay"
    q = {name: res.quality[:, io.QUALITY_ORDER.index(name)] for name in io.QUALITY_ORDER}
    for name in ("VY", "SIDESLIP", "FY_FL", "FY_FR", "FY_RL", "FY_RR"):
        assert (q[name][fy] != 0).all(), f"{name} sent VALID while the sum of Fy was off"
    # the longitudinal forces are not blamed for it
    assert not (bits & cs.SUM_FX).any()


def _cycles(u, x, p, y, c, n):
    for _ in range(n):
        cs.check_consistency(u, x, p, y, c)


def test_the_sums_trip_and_clear_with_hysteresis():
    p = load_params("cr_vehicle1").to_array()
    u, x, y = np.zeros(ob.N_U), np.zeros(ob.N_X), np.zeros(ob.N_Y)
    c = new_counters()
    for k in range(4):
        u[ob.OMEGA + k] = 20.0 / p[P_RR + k]
        y[ob.FZ + k] = p[P_M] * p[P_G] / 4.0
    grav = p[P_K_GRAV] if p[P_K_PRESENT] == 1.0 else 0.0
    ay = 3.0
    u[ob.AY] = ay * (1.0 + p[P_G] * p[P_KS_ROLL_GRAD] * grav)  # as the IMU reads it, tilted
    mg = p[P_M] * p[P_G]
    x[ob.FY : ob.FY + 4] = (p[P_M] * ay) / 4.0  # consistent: nothing flagged
    _cycles(u, x, p, y, c, 300)
    assert c[C_SUM_FAULT] == 0
    x[ob.FY : ob.FY + 4] = (p[P_M] * ay + 0.12 * mg) / 4.0  # 0.12 g off: beyond 0.08
    _cycles(u, x, p, y, c, 20)
    assert c[C_SUM_FAULT] == 0, "flagged before the 1 s mean square grew"
    _cycles(u, x, p, y, c, 300)
    assert c[C_SUM_FAULT] == cs.SUM_FY
    x[ob.FY : ob.FY + 4] = (p[P_M] * ay + 0.06 * mg) / 4.0  # between half and the limit: held
    _cycles(u, x, p, y, c, 500)
    assert c[C_SUM_FAULT] == cs.SUM_FY
    x[ob.FY : ob.FY + 4] = (p[P_M] * ay) / 4.0
    _cycles(u, x, p, y, c, 500)
    assert c[C_SUM_FAULT] == 0
    y[ob.FZ : ob.FZ + 4] = 1.1 * mg / 4.0  # the loads 10 % over the weight
    _cycles(u, x, p, y, c, 400)
    assert c[C_SUM_FAULT] == cs.SUM_FZ
    for k in range(4):  # standing still: not judged (the flag holds)
        u[ob.OMEGA + k] = 0.5
    y[ob.FZ : ob.FZ + 4] = mg / 4.0
    _cycles(u, x, p, y, c, 400)
    assert c[C_SUM_FAULT] == cs.SUM_FZ
