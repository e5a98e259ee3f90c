"""An offset that starts with a step keeps the estimates resting on it DEGRADED until it is named.

ecu/runtime/steps.py: a step of ay - r v beyond STEP_AY_RES in a cycle, or of ax beyond
STEP_AX, is remembered and keeps its cross-check pending (ecu/runtime/pending.py) until the
check names the sensor or its fast residual is back. Before, on the multi-body plant
(accelerating in a turn, vehicle 1, realistic sensors, ekf): ay 1 m/s^2 off from 2 s moved the
loads 42 daN and went out VALID until ACCEL_FAULT at 2.45 s; ax 1 m/s^2 off moved the torques
and loads, sent VALID, named late or never. Here, in the ekf mode (the default) and the paper
mode, what was sent VALID after the onset is within the integrity bench's bounds (1.5x the
fault-free run's figure or the SPEC goal), and a spike of the residual pends a few cycles only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.integrity.test_crosscheck import MODES, ONSET, Rec, _fault
from tests.integrity.test_steps import _sent_valid_stays_right
from vecu.ecu.observer import new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import pending, steps
from vecu.ecu.runtime.integrity_slots import I_AYR, I_STEP_RES
from vecu.ecu.runtime.iomap import QI_FX, QI_FY, QI_FZ, QI_R, QI_T, QI_VY, QI_YAW
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.residual import DT, FAST_TAU, judge
from vecu.ecu.runtime.slots import C_PENDING, C_STEPS_PENDING, new_counters

SCENARIO, VEHICLE, DURATION = "accel_in_turn", 1, 4.0
# what rests on each sensor (ecu/runtime/quality.py: _lateral_degraded, _longitudinal_degraded)
RESTING = {"ay_offset": (QI_FY, QI_FZ), "ax_offset": (QI_FX, QI_T, QI_FZ)}


@pytest.fixture(scope="module")
def clean() -> dict[str, Rec]:
    return {m: Rec(m, (), duration=DURATION, scenario=SCENARIO, vehicle=VEHICLE) for m in MODES}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", sorted(RESTING))
def test_an_offset_step_is_not_sent_valid_before_it_is_named(mode, kind, clean):
    rec = Rec(mode, _fault(kind, size=1.0), duration=DURATION, scenario=SCENARIO, vehicle=VEHICLE)
    assert rec.res.counters["steps_pending"] >= 1, "the step was seen"
    at = np.flatnonzero(rec.t >= ONSET + 0.02)[0]  # the step's cycle, aligned to the truth
    for qi in RESTING[kind]:
        sent = rec.q[at : at + 10, qi : qi + 4]
        assert (sent != Q_VALID).all(), f"{kind}: estimates {qi}.. sent VALID after the step"
    assert not (bad := _sent_valid_stays_right(rec, clean[mode])), f"{kind} sent VALID: {bad}"


def test_an_ay_offset_step_in_a_transient_stays_pending_as_the_transient_fades():
    """ay 1 m/s^2 off from 2 s in a sine with dwell (ekf, vehicle 1): the step came on 0.8 m/s^2
    of transient residual (dVy/dt) and the check is suspended at the limit; when the transient
    fell away the fast residual was back near where it had been, and Vy, Fy and Fz went out
    VALID (0.18 m/s, 0.11, 49 daN; fault-free 0.057, 0.039, 25) until ACCEL_FAULT at 4.0 s.
    Only a quiet residual explains a step (``steps.step_pending``)."""
    kw = {"duration": 5.0, "scenario": "sine_with_dwell", "vehicle": 1}
    rec, ref = Rec("ekf", _fault("ay_offset", size=1.0), **kw), Rec("ekf", (), **kw)
    assert rec.res.counters["steps_pending"] >= 1, "the step was seen"
    bad = [b for b in _sent_valid_stays_right(rec, ref) if b.split("_")[0] in ("vy", "fy", "fz")]
    assert not bad, f"what rests on ay sent VALID: {bad}"


@pytest.mark.parametrize("mode", MODES)
def test_a_gyro_offset_step_is_not_sent_valid_in_a_sine_with_dwell(mode):
    """5 deg/s from 2 s, at the sine's first peak: the gyro's check is suspended at the limit
    and named it 1.3-1.45 s later (vehicles 1, 2); the yaw angle went out VALID 6 deg off."""
    kw = {"duration": 5.0, "scenario": "sine_with_dwell", "vehicle": 1}
    rec, ref = Rec(mode, _fault("gyro_offset", size=math.radians(5.0)), **kw), Rec(mode, (), **kw)
    assert rec.res.counters["steps_pending"] >= 1, "the step was seen"
    at = np.flatnonzero(rec.t >= ONSET + 0.02)[0]
    assert (rec.q[at : at + 10, [QI_R, QI_YAW, QI_VY]] != Q_VALID).all(), "sent VALID"
    bad = [b for b in _sent_valid_stays_right(rec, ref) if b.split("_")[0] in ("yaw", "vy", "fy")]
    assert not bad, f"what rests on the gyro sent VALID: {bad}"


def test_fault_free_runs_have_no_step_pending(clean):
    for mode, rec in clean.items():
        assert rec.res.counters["steps_pending"] == 0, f"{mode}: a step seen fault-free"


# --- the kernels ------------------------------------------------------------------------------


def _cycle(x, c, res: float, moving=True, named=False, quiet=True, gyro_out=False) -> bool:
    """One cycle of ay's stage as the cross-check runs it; True when ay's check is pending."""
    i = ob.X_INTEG + I_AYR
    pending.clear(c)
    steps.ay_residual_step(x, c, res, True, gyro_out)
    steps.step_seen(x, 0, i, quiet, 0.0)  # (a quiet level of 0: no offset)
    judge(x, i, res, DT / 0.5, 100.0, False, False)  # its residual, far below any limit
    steps.step_pending(x, c, 0, i, named, moving, quiet, pending.PEND_AY)
    return bool(c[C_PENDING] & pending.PEND_AY)


def _steady(res: float = 0.1, quiet: bool = True):
    x, c = new_state(), new_counters()
    x[ob.X_INTEG + I_STEP_RES] = res  # primed (the cycle before)
    assert not any(_cycle(x, c, res, quiet=quiet) for _ in range(20)), "a steady residual"
    return x, c


def test_a_spike_pends_until_it_goes_a_lasting_step_until_named():
    x, c = _steady()
    assert _cycle(x, c, 0.1 + 1.5 * steps.STEP_AY_RES), "a step beyond STEP_AY_RES: pending"
    assert not _cycle(x, c, 0.1), "it went back in the next cycle: a spike"
    assert not _cycle(x, c, 0.1 + 0.8 * steps.STEP_AY_RES), "a smaller step is left to the limit"
    x, c = _steady()
    lasting = [_cycle(x, c, 1.1) for _ in range(int(3 * FAST_TAU / DT) + 100)]
    assert all(lasting), "a step that lasts keeps the check pending"
    assert not _cycle(x, c, 1.1, named=True) and not _cycle(x, c, 1.1), "named: the flag rules"
    assert c[C_STEPS_PENDING] == 1, "one step"
    x, c = _steady()
    _cycle(x, c, 1.1)
    assert not _cycle(x, c, 1.1, moving=False), "the car stopped: nothing rests on it"


def test_no_step_of_ay_s_residual_while_the_gyro_is_out():
    """With the gyro out, r v is the wheels' yaw rate times v, ~0.6 m/s^2 of noise a sample at
    20 m/s: no step is taken from it, and one pending when the gyro went out is dropped."""
    x, c = _steady()
    assert _cycle(x, c, 1.1), "a step, the gyro in"
    assert not _cycle(x, c, 1.1, gyro_out=True), "the gyro goes out: the reference changed"
    jump = 1.5 * steps.STEP_AY_RES
    noisy = [_cycle(x, c, 0.1 + (k % 2) * jump, gyro_out=True) for k in range(20)]
    assert not any(noisy) and c[C_STEPS_PENDING] == 1


def test_a_step_explained_by_its_residual_coming_back_while_quiet():
    x, c = _steady()
    ramp = [_cycle(x, c, 1.1 - 0.1 * k) for k in range(11)]  # a brake onset dv/dt caught up
    assert ramp[0] and not any(_cycle(x, c, 0.1) for _ in range(steps.STEP_SETTLE + 5))


def test_a_step_in_a_transient_is_not_explained_by_the_transient_falling_away():
    """A sine with dwell: 0.8 m/s^2 of residual is dVy/dt; ay's 1 m/s^2 offset steps in, then
    the transient falls away and leaves the offset (measured: it read as "back")."""
    x, c = _steady(0.8, quiet=False)
    assert _cycle(x, c, 1.8, quiet=False)
    fade = [_cycle(x, c, 1.8 - 0.8 * k / 30, quiet=False) for k in range(31)]
    assert all(fade), "no evidence in a transient"
    assert all(_cycle(x, c, 1.0) for _ in range(50)), "quiet, the residual is the offset's"


@pytest.mark.parametrize("mode", MODES)
def test_a_gyro_frozen_while_a_wheel_is_near_lifting_is_named_at_once(mode):
    """steps.FROZEN_DRIFT_HELD: the gyro stuck at 2 s in vehicle 1's sine with dwell (ay 9-10
    m/s^2, an inner wheel near lifting, so the wheels' checks hold) is named within 0.2 s of
    its onset (it was 0.85 s: the frozen check waited for the wheels' checks)."""
    rec = Rec(mode, _fault("gyro_stuck"), duration=2.6, scenario="sine_with_dwell", vehicle=1)
    found = np.flatnonzero((rec.t >= ONSET) & (rec.gyro >= 2))
    assert found.size and rec.t[found[0]] - ONSET < 0.2, rec.t[found[:1]] - ONSET
