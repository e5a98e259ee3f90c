"""The integrity monitor's rules (``ecu.runtime.integrity``) on the multi-body plant, both modes.

Guards:
  * the spike run length (G_SPIKE_MAX): a lasting step of the wheel speeds is taken after
    G_SPIKE_MAX samples, never more are replaced, and a later spike is replaced again;
  * the substitute of a flagged (mis-scaled) wheel in a turn: its partner's speed carried
    across the track with the right sign, so it is close to what the wheel really turns at,
    for a left and a right wheel;
  * the ax offset monitor (ax minus the wheels' dv/dt): an ax offset beyond its range is
    flagged, straight braking and accelerating without a fault are not.
Faults are injected into the sensor samples (well-formed frames: only the monitor can tell).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import faulty, record, straight_pedal
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.iomap import I_WS, O_OFS_FLAG, O_WS_FAULT
from vecu.ecu.runtime.slots import G_SPIKE_MAX
from vecu.plant.sensors import slots as S
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"paper": MODE_PAPER, "ekf": MODE_EKF}
WHEELS = ("FL", "FR", "RL", "RR")
TURN = "paper_braking_in_turn"  # straight 1 s, into a 100 m radius by 3 s, brakes from 4 s


def _held_and_received(run: EmbeddedRun) -> tuple[np.ndarray, np.ndarray]:
    """The wheel speeds the observer was given (u) and the ones received in the frames."""
    e = run.ecu
    received = np.array([e.inputs.values[e.io[I_WS + k]] for k in range(4)])
    return e.u[ob.OMEGA : ob.OMEGA + 4].copy(), received


@pytest.mark.parametrize("mode", ["ekf", "paper"])
def test_a_lasting_step_is_taken_after_the_spike_run_length(mode: str):
    t_step, t_spike = 2.0, 3.0
    run = EmbeddedRun(TURN, mode=MODES[mode], vehicle=2, truth=False, duration=3.5)
    n_max = int(run.ecu.cfg[G_SPIKE_MAX])
    assert n_max >= 1

    def step(t: float, meas) -> None:
        if t >= t_step - 1e-6:  # every wheel 8 rad/s (2.8 m/s) up, and it stays
            meas[S.WS : S.WS + 4] += 8.0
        if abs(t - t_spike) < 1e-6:  # later one spike on FL alone
            meas[S.WS] += 8.0

    faulty(run, step)
    rows = record(run, _held_and_received)
    res = run.run()
    t = np.array([a for a, _ in rows])
    held = np.array([b[0] for _, b in rows])
    got = np.array([b[1] for _, b in rows])
    replaced = np.abs(held - got) > 1e-9
    i0 = int(np.argmin(np.abs(t - t_step)))
    assert not replaced[:i0].any(), "nothing replaced before the step"
    for k, w in enumerate(WHEELS):
        n = int(replaced[i0 : i0 + 50, k].sum())
        assert n == n_max, f"{w}: {n} samples of the lasting step replaced, not {n_max}"
        assert replaced[i0 : i0 + n_max, k].all(), f"{w}: the first {n_max} samples replaced"
        assert not replaced[i0 + n_max : i0 + 50, k].any(), f"{w}: taken after {n_max}"
    i1 = int(np.argmin(np.abs(t - t_spike)))
    assert replaced[i1, 0] and not replaced[i1, 1:].any(), "a later spike is replaced again"
    assert res.counters["spikes_FL"] == n_max + 1
    for w in WHEELS[1:]:
        assert res.counters[f"spikes_{w}"] == n_max


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("bad", [2, 1], ids=["RL", "FR"])
def test_the_substitute_of_a_flagged_wheel_in_a_turn_is_its_true_speed(mode: str, bad: int):
    # 100 m radius at 70 km/h: yaw rate ~0.19 rad/s, the inner and outer wheels ~1.5 % apart
    t_fault = 2.0
    run = EmbeddedRun(TURN, mode=MODES[mode], vehicle=2, truth=False, duration=3.95)
    clean: dict[float, float] = {}

    def wrong_tire(t: float, meas) -> None:
        clean[round(t, 2)] = float(meas[S.WS + bad])  # what the wheel really turns at
        if t >= t_fault:
            meas[S.WS + bad] *= 1.27

    faulty(run, wrong_tire)
    rows = record(
        run,
        lambda r: (r.ecu.u[ob.OMEGA + bad], r.ecu.outputs.values[r.ecu.io[O_WS_FAULT + bad]]),
    )
    run.run()
    flagged = [(t, u) for t, (u, ws) in rows if ws == 2 and t > t_fault]
    assert len(flagged) > 150, "the mis-scaled wheel is flagged (and replaced) from ~2.15 s"
    err = np.array([u - clean[t] for t, u in flagged])
    # the track term alone is 2 E r / R ~ 0.8 rad/s: a wrong sign doubles it the wrong way
    assert abs(err.mean()) < 0.25, f"substitute of {WHEELS[bad]} off by {err.mean():+.2f} rad/s"
    assert np.abs(err).max() < 0.8


def _ax_flag(run: EmbeddedRun) -> float:
    return float(run.ecu.outputs.values[run.ecu.io[O_OFS_FLAG + 2]])


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    ("brake", "throttle"), [(150.0, 0.0), (200.0, 0.0), (0.0, 0.3)],
    ids=["braking-0.9", "braking-1.2", "accelerating+1.0"],
)  # fmt: skip
def test_straight_braking_or_accelerating_raises_no_ax_offset_flag(mode, brake, throttle):
    # |ax| 0.9 to 1.2 m/s^2 for 2.5 s: under STEADY_AX, so the monitor judges all of it
    run = EmbeddedRun(straight_pedal(18.0, 1.5, 4.0, brake=brake, throttle=throttle),
                      mode=MODES[mode], truth=True)  # fmt: skip
    rows = record(run, _ax_flag)
    res = run.run()
    dv = np.gradient(res.truth["vx"], 0.01)[(res.t > 2.0) & (res.t < 3.9)]
    assert 0.8 < abs(dv.mean()) < 1.4  # [m/s^2] the scenario is what it claims
    flags = np.array([f for _t, f in rows])
    assert not flags.any(), f"ax offset flagged in {int(flags.sum())} fault-free cycles"
    assert res.counters["offset_cycles_ax"] == 0


@pytest.mark.parametrize("mode", MODES)
def test_an_ax_offset_beyond_its_range_is_flagged(mode: str):
    # 2.5 m/s^2 (limit 1.5) while braking at ~1.2 m/s^2: the IMU reads ~+1.3, under STEADY_AX
    run = EmbeddedRun(straight_pedal(20.0, 1.5, 4.0, brake=200.0), mode=MODES[mode], truth=False)

    def offset(t: float, meas) -> None:
        meas[S.AX] += 2.5

    faulty(run, offset)
    rows = record(run, _ax_flag)
    res = run.run()
    t = np.array([a for a, _ in rows])
    flags = np.array([f for _t, f in rows])
    on = np.flatnonzero(flags == 1.0)
    assert on.size and t[on[0]] < 3.5, "flagged within 2 s of straight, steady braking"
    assert flags[t >= 3.5].all(), "and it stays flagged"
    assert res.counters["offset_cycles_ax"] > 0
