"""Faults that start with a step are out before any estimate moves (ecu/runtime/steps.py).

On the multi-body plant (paper's braking in turn, vehicle 2, realistic sensors), in the ekf
mode (the default) and the paper mode: a flipped ay or steering sign, a gyro that froze, an
ax whose sign flipped before a braking. Before these stages, the cross-checks' low-passed
residuals named them 50-660 ms late and what was sent VALID meanwhile carried the fault
(ay: Fy 1020 N, Fz 510 N; steering: Vy 0.25 m/s, Fy 550 N; stuck gyro: yaw 1.0 deg; ax: Fx
990 N). Here every estimate sent VALID after the onset stays within 1.5x the largest error
the fault-free run sent VALID (or the SPEC goal where that is larger): the figures of SPEC 5,
as the integrity bench judges them (tools/bench/integrity_verdict.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.integrity.test_crosscheck import MODES, ONSET, Rec, _fault
from vecu.ecu.observer import load_params, new_input, new_state
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import steps
from vecu.ecu.runtime.iomap import QI_YAW
from vecu.ecu.runtime.quality import Q_VALID
from vecu.ecu.runtime.slots import C_HELD, C_INPUT_STEPS, new_counters
from vecu.tools.bench.integrity_verdict import FIGURES, verdict
from vecu.tools.bench.valid_metrics import valid_metrics


@pytest.fixture(scope="module")
def clean() -> dict[str, Rec]:
    return {m: Rec(m) for m in MODES}


def _sent_valid_stays_right(rec: Rec, ref: Rec) -> list[str]:
    """The figures of SPEC 5 over what was sent VALID (``valid_metrics``) that the integrity
    bench calls MISS: beyond 1.5x the fault-free run's and beyond the SPEC goal."""
    got, base = valid_metrics(rec.res), valid_metrics(ref.res)
    return [
        f"{key} {got[key]:.3g} against {base[key]:.3g}"
        for key, _ in FIGURES
        if verdict(key, got.get(key), base.get(key)) == "MISS"
    ]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", ["ay_sign", "steer_sign"])
def test_a_sign_flipped_in_a_turn_is_out_before_it_reaches_the_estimates(mode, kind, clean):
    rec = Rec(mode, _fault(kind))
    assert rec.detected() < 0.1, f"{kind}: named {rec.detected():.2f} s after the onset"
    assert not (rec.ws != 0).any(), "not a wheel"
    assert not (bad := _sent_valid_stays_right(rec, clean[mode])), f"{kind} sent VALID: {bad}"


@pytest.mark.parametrize("mode", MODES)
def test_a_frozen_gyro_is_out_before_the_yaw_angle_drifts(mode, clean):
    rec = Rec(mode, _fault("gyro_stuck"))
    found = np.flatnonzero(rec.gyro >= 2)
    assert found.size and rec.t[found[0]] - ONSET < 0.3, "a frozen gyro is named at once"
    ok = (rec.q[:, QI_YAW] == Q_VALID) & (rec.t >= ONSET)
    yaw = np.abs(np.degrees(rec.res.est["yaw"] - clean[mode].res.est["yaw"]))[ok]
    assert yaw.size == 0 or yaw.max() < 0.37, "the yaw angle sent VALID drifted (SPEC 0.37 deg)"
    assert not (bad := _sent_valid_stays_right(rec, clean[mode])), f"sent VALID: {bad}"


def test_ax_against_the_wheels_at_a_brake_onset_is_held_out_at_once(clean):
    """ax's sign flipped at 2 s, coasting; the braking starts at 4 s: the wheels slow down
    while ax reads a push. Held out from the first cycle (u's ax := dv/dt), named after
    AX_OPPOSITE_CYCLES; Fx and the torques sent VALID keep their fault-free size."""
    rec = Rec("ekf", _fault("ax_sign"))
    named = np.flatnonzero((rec.t > ONSET) & (rec.accel == 1))
    assert named.size and rec.t[named[0]] < 4.3, "ax is named within the braking's onset"
    assert not (bad := _sent_valid_stays_right(rec, clean["ekf"])), f"sent VALID: {bad}"


def test_a_drive_turning_into_a_braking_is_no_ax_fault():
    """Where a drive turns into a braking the wheels' low-passed dv/dt lags ax by ~0.1 s:
    opposite signs for 5-6 cycles, held but never named."""
    rec = Rec("ekf", (), duration=8.0, scenario="accel_then_brake", vehicle=1)
    assert not rec.fault.any() and not rec.accel.any()


# --- the kernels ------------------------------------------------------------------------------


def _primed():
    u, x, c = new_input(), new_state(), new_counters()
    p = load_params("cr_vehicle2").to_array()
    u[ob.AY], u[ob.AX], u[ob.DELTA], u[ob.DELTA + 1] = 1.0, -0.5, 0.02, 0.021
    u[ob.YAW_RATE] = 0.3
    steps.prime_steps(u, x)
    return u, x, p, c


def test_a_spike_is_held_and_a_step_that_lasts_is_taken_and_judged():
    u, x, p, c = _primed()
    u[ob.AY] = 6.0  # a spike of one sample
    assert steps.hold_steps(u, x, p, c) == 0 and u[ob.AY] == 1.0 and c[C_HELD] == steps.HELD_AY
    u[ob.AY] = 1.1  # back: taken, nothing seeded
    assert steps.hold_steps(u, x, p, c) == 0 and u[ob.AY] == 1.1 and c[C_HELD] == 0
    seeds = []
    for _ in range(steps.HOLD_CYCLES + 1):  # the steering's sign flipped: a step that lasts
        u[ob.DELTA], u[ob.DELTA + 1] = -0.02, -0.021
        seeds.append(steps.hold_steps(u, x, p, c))
    assert seeds == [0] * steps.HOLD_CYCLES + [steps.SEED_STEER]
    assert u[ob.DELTA] == -0.02, "taken after the hold"
    assert c[C_INPUT_STEPS] == 2, "one spike, one step"
    u[ob.AX] = -0.5 + 0.9 * steps.AX_JUMP  # a brake onset's change: not a step
    assert steps.hold_steps(u, x, p, c) == 0 and c[C_HELD] == 0


def test_a_gyro_is_frozen_only_while_the_wheels_yaw_rate_moves():
    _, x, _, _ = _primed()
    r_w = 0.3
    for _ in range(50):  # a noise-free gyro in a steady turn repeats itself: no fault
        assert not steps.frozen_gyro(x, 0.3, r_w, True, False)
    hits = [steps.frozen_gyro(x, 0.3, r_w - 0.002 * k, True, False) for k in range(1, 60)]
    assert any(hits), "frozen while the wheels' yaw rate fell 0.1 rad/s"
    assert not any(hits[: steps.FROZEN_CYCLES - 1])
    _, x, _, _ = _primed()
    rng = np.random.default_rng(0)  # a live gyro never repeats a reading
    assert not any(
        steps.frozen_gyro(
            x, round(0.3 + 1e-3 * rng.standard_normal(), 4), 0.3 - 0.002 * k, True, False
        )
        for k in range(60)
    )
    assert math.isfinite(x[ob.X_INTEG + steps.I_RW_LP])


def test_a_frozen_gyro_is_named_while_the_wheels_checks_hold_only_on_a_larger_drift():
    """A wheel near lifting (the checks hold): the wheels' yaw rate must move
    FROZEN_DRIFT_HELD, not FROZEN_DRIFT, away from the frozen reading."""
    for held, drift, named in ((True, 0.06, False), (True, 0.16, True), (False, 0.16, False)):
        _, x, _, _ = _primed()
        steps.frozen_gyro(x, 0.3, 0.3, False, held)  # the reading of the freeze
        r_w = [0.3 - min(drift / 40.0 * k, drift) for k in range(1, 80)]  # then it stays
        hits = [steps.frozen_gyro(x, 0.3, r, False, held) for r in r_w]
        assert any(hits) == named, (held, drift)
