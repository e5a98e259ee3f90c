"""The quality rules of ``ecu.runtime.quality.apply_quality`` that a whole run rarely reaches.

Guards: a wheel near its friction peak (y QUALITY == Q_PAST_PEAK) makes that wheel's T, FX and
FY DEGRADED and nothing else (every mode); in the ekf mode a standard deviation above its
class (SD_VX, SD_VY, SD_R, SD_F, SD_T) makes the estimates it belongs to DEGRADED, and one
below it does not. ``apply_quality`` is called directly on an ECU's own arrays, from a state
where every estimate is VALID.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import quality as Q
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import (
    N_QUALITY,
    QI_BETA,
    QI_FX,
    QI_FY,
    QI_FZ,
    QI_R,
    QI_T,
    QI_VX,
    QI_VY,
    QI_YAW,
)
from vecu.ecu.runtime.slots import C_OFFSET_FLAGS

MODES = {"paper": MODE_PAPER, "ekf": MODE_EKF}


def _ecu(mode: int) -> ObserverEcu:
    e = ObserverEcu(None, params="cr_vehicle2", mode=mode)
    e.y[ob.CONVERGED] = 1.0
    for k in range(4):
        e.y[ob.QUALITY + k] = ob.Q_OK
    return e


def _quality(e: ObserverEcu) -> np.ndarray:
    q = np.full(N_QUALITY, -1.0)
    Q.apply_quality(True, e.io, e.x, e.y, e.c, e.cfg, e.outputs.values, q)
    return q


@pytest.mark.parametrize("mode", MODES)
def test_the_baseline_is_valid(mode: str):
    assert (_quality(_ecu(MODES[mode])) == Q.Q_VALID).all()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("k", range(4))
def test_a_wheel_past_its_peak_degrades_its_own_torque_and_forces(mode: str, k: int):
    e = _ecu(MODES[mode])
    e.y[ob.QUALITY + k] = ob.Q_PAST_PEAK
    q = _quality(e)
    own = {QI_T + k, QI_FX + k, QI_FY + k}
    for i in range(N_QUALITY):
        want = Q.Q_DEGRADED if i in own else Q.Q_VALID
        assert q[i] == want, f"estimate {i}: {q[i]} with wheel {k} past its peak"


SD_CASES = [
    ("SD_VX", ob.SD_VX, Q.SD_VX, {QI_VX}),
    ("SD_VY", ob.SD_VY, Q.SD_VY, {QI_VY, QI_BETA}),
    ("SD_R", ob.SD_R, Q.SD_R, {QI_R}),
    *[(f"SD_FX{k}", ob.SD_FX + k, Q.SD_F, {QI_FX + k}) for k in range(4)],
    *[(f"SD_FY{k}", ob.SD_FY + k, Q.SD_F, {QI_FY + k}) for k in range(4)],
    *[(f"SD_T{k}", ob.SD_T + k, Q.SD_T, {QI_T + k}) for k in range(4)],
]


@pytest.mark.parametrize(("slot", "limit", "degraded"), [c[1:] for c in SD_CASES],
                         ids=[c[0] for c in SD_CASES])  # fmt: skip
def test_ekf_a_deviation_above_its_class_degrades_its_estimates(slot, limit, degraded):
    e = _ecu(MODE_EKF)
    e.y[slot] = 0.8 * limit  # below the class: still VALID
    assert (_quality(e) == Q.Q_VALID).all()
    e.y[slot] = 1.5 * limit
    q = _quality(e)
    for i in range(N_QUALITY):
        want = Q.Q_DEGRADED if i in degraded else Q.Q_VALID
        assert q[i] == want, f"estimate {i}: {q[i]} with {slot} at 1.5x its limit"


OFFSET_CASES = {
    # flag bit: (estimates INVALID, estimates DEGRADED)
    "gyro": (1, {QI_R, QI_YAW}, {QI_VY, QI_BETA, *range(QI_FY, QI_FY + 4)}),
    "ay": (2, set(), {QI_VY, QI_BETA, *range(QI_FY, QI_FY + 4), *range(QI_FZ, QI_FZ + 4)}),
    "ax": (4, set(), {QI_VX, *range(QI_FX, QI_FX + 4), *range(QI_T, QI_T + 4),
                      *range(QI_FZ, QI_FZ + 4)}),
}  # fmt: skip


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("offset", OFFSET_CASES)
def test_an_offset_beyond_its_range_lowers_what_depends_on_it(mode: str, offset: str):
    bit, invalid, degraded = OFFSET_CASES[offset]
    e = _ecu(MODES[mode])
    e.c[C_OFFSET_FLAGS] = bit
    q = _quality(e)
    for i in range(N_QUALITY):
        want = Q.Q_INVALID if i in invalid else Q.Q_DEGRADED if i in degraded else Q.Q_VALID
        assert q[i] == want, f"estimate {i}: {q[i]} with the {offset} offset flagged"
