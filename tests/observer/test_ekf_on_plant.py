"""The ekf mode on the multi-body plant (vehicle 2, realistic sensors): behaviour that only a
whole run shows.

Guards, each against a real run:
  * the wheel-speed innovation gate (``gate`` in ``[estimator.noise]``, 5 sigma): a sample
    3 sigma off is taken, one 8 sigma off is gated (y GATED), and fault-free driving is
    (almost) never gated;
  * the offset learning condition (``ekf_cycle``, step 3): the offsets learnt while driving
    straight do not move in a steady turn;
  * CONVERGED uses the IMU's innovations too: a gyro or ax step the model contradicts drops it;
  * the restart after a freeze (``ecu.runtime.cycle``): after an outage of the wheel speeds
    through hard braking, the estimates are right again soon after the frames return.
Sigma of a wheel's innovation is read from the filter's covariance (documented slots of
``ecu.observer.ekf_slots``) and the ABS noise of the vehicle file, never from the gate.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.integrity.runs import faulty, record, straight_pedal
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_params import noise_slot
from vecu.ecu.observer.ekf_slots import KW, XP
from vecu.ecu.runtime import slots as rs
from vecu.ecu.runtime.crosscheck import XF_AX, XF_AY
from vecu.plant.sensors import slots as SS
from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.rig.embedded import EmbeddedRun

NK = S.NK
TURN = "paper_braking_in_turn"  # straight 1 s, into a 100 m radius by 3 s, brakes from 4 s


def _wheel_sigma(run: EmbeddedRun, k: int) -> float:
    """Sigma of wheel k's next innovation: sqrt(P_ww + abs_sigma^2), the filter's own."""
    P = run.ecu.x[XP : XP + NK * NK].reshape(NK, NK)
    return float(np.sqrt(P[KW + k, KW + k] + run.ecu.p[noise_slot("abs_sigma")] ** 2))


def _gated(run: EmbeddedRun) -> np.ndarray:
    return run.ecu.y[S.GATED : S.GATED + 4].copy()


def test_fault_free_driving_is_almost_never_gated():
    run = EmbeddedRun(TURN, mode=MODE_EKF, vehicle=2, truth=False, duration=4.0)
    rows = record(run, _gated)
    run.run()
    gated = np.array([g for _t, g in rows])
    assert gated.sum() <= 2, f"{int(gated.sum())} of {gated.size} fault-free samples gated"


def test_a_sample_3_sigma_off_is_taken_and_one_8_sigma_off_is_gated():
    run = EmbeddedRun(TURN, mode=MODE_EKF, vehicle=2, truth=False, duration=3.9)
    # one-sample offsets, 0.15 s apart (the filter settles in between), every wheel in turn
    # (2.5 rad/s + 5 % of the speed, the integrity monitor's spike gate, is not reached)
    times = np.round(np.arange(1.0, 3.8, 0.15), 2)
    plan = {t: (i % 4, 3.0 if i % 2 == 0 else 8.0, 1.0 if i % 3 else -1.0)
            for i, t in enumerate(times)}  # fmt: skip
    injected: dict[float, tuple[int, float]] = {}

    def offset(t: float, meas) -> None:
        key = round(t, 2)
        if key in plan and abs(t - key) < 1e-6:
            k, n_sigma, sign = plan[key]
            meas[SS.WS + k] += sign * n_sigma * _wheel_sigma(run, k)
            injected[key] = (k, n_sigma)

    faulty(run, offset)
    rows = record(run, _gated)
    run.run()
    gated = {round(t, 2): g for t, g in rows}
    assert len(injected) == len(times)
    taken = [t for t, (k, n) in injected.items() if n == 3.0 and gated[t][k] == 0.0]
    caught = [t for t, (k, n) in injected.items() if n == 8.0 and gated[t][k] == 1.0]
    n3 = sum(1 for _k, n in injected.values() if n == 3.0)
    n8 = len(injected) - n3
    # an innovation of 3 sigma plus the sample's own noise stays below 5 sigma
    assert len(taken) >= n3 - 1, f"only {len(taken)} of {n3} samples 3 sigma off were taken"
    assert len(caught) == n8, f"only {len(caught)} of {n8} samples 8 sigma off were gated"
    for t, g in gated.items():  # and the other wheels of those cycles were not
        if t in injected:
            k = injected[t][0]
            assert g[[j for j in range(4) if j != k]].sum() == 0.0, t


def test_the_learnt_offsets_do_not_move_in_a_steady_turn():
    # the 'offsets' sensors: a gyro 0.5 deg/s and accelerometers 0.1 m/s^2 off, learnt in the
    # first straight second; the turn (1.5 s ->) must not teach them the tire model's errors
    run = EmbeddedRun(TURN, mode=MODE_EKF, vehicle=2, truth=False, duration=3.95,
                      sensors="offsets")  # fmt: skip
    rows = record(run, lambda r: r.ecu.y[[S.OFS_YAW_RATE, S.OFS_AY, S.OFS_AX]].copy())
    run.run()
    t = np.array([a for a, _ in rows])
    ofs = np.array([b for _, b in rows])
    before = ofs[np.argmin(np.abs(t - 1.5))]
    turn = (t > 1.5) & (t < 3.95)
    drift = np.abs(ofs[turn] - before).max(axis=0)
    assert drift[0] < 1e-5, f"gyro offset moved by {drift[0]:.2e} rad/s in the turn"
    assert drift[1] < 1e-3, f"ay offset moved by {drift[1]:.3f} m/s^2 in the turn"
    assert drift[2] < 1e-3, f"ax offset moved by {drift[2]:.3f} m/s^2 in the turn"


@pytest.mark.parametrize(
    ("signal", "step"),
    [(SS.YAW_RATE, 0.08), (SS.AX, -3.0), (SS.AY, 6.0)],
    ids=["gyro+0.08rad/s", "ax-3m/s2", "ay+6m/s2"],
)
def test_an_imu_that_contradicts_the_model_drops_converged(signal: int, step: float):
    t_step = 2.0
    run = EmbeddedRun(TURN, mode=MODE_EKF, vehicle=2, truth=False, duration=3.2)

    def offset(t: float, meas) -> None:
        if t >= t_step:
            meas[signal] += step

    faulty(run, offset)
    rows = record(run, lambda r: r.ecu.c[rs.C_CONVERGED])
    out = record(run, lambda r: r.ecu.c[rs.C_XFLAGS] & (XF_AX | XF_AY))
    run.run()
    t = np.array([a for a, _ in rows])
    conv = np.array([b for _, b in rows])
    assert conv[(t > 1.5) & (t < t_step)].all(), "converged before the step"
    after = (t >= t_step) & (t < t_step + 1.0)
    # an accelerometer's step no car makes is held and judged by the cross-checks before
    # the filter sees it (ecu/runtime/steps.py): taken out at once is the other right answer
    # (the gyro's 0.08 rad/s passes its spike stage and its vote: the filter's NIS must say)
    taken_out = np.array([b for _, b in out])[(t >= t_step) & (t < t_step + 0.1)].any()
    assert taken_out or not conv[after].all(), "the IMU contradicts the model: CONVERGED must drop"
    if signal == SS.YAW_RATE:
        assert not conv[after].all(), "the gyro contradicts the model: CONVERGED must drop"


@pytest.mark.parametrize("mode", [MODE_EKF, MODE_PAPER], ids=["ekf", "paper"])
def test_estimates_are_right_soon_after_a_wheel_speed_outage_through_braking(mode: int):
    # both wheel-speed frames lost for 0.8 s while braking at ~4 m/s^2: the car is ~3 m/s
    # slower when they return (the IMU and the steering stay valid)
    t0, t1 = 1.5, 2.3
    run = EmbeddedRun(
        straight_pedal(25.0, 1.0, 3.3, brake=1000.0), mode=mode, truth=True,
        bus_wrapper=bus_wrapper(f"drop:ids=0xA0/0xA1,start={t0},stop={t1}"),
    )  # fmt: skip
    res = run.run()
    assert res.counters["resyncs"] == 1
    back = np.flatnonzero((res.t >= t1) & (res.valid == 1))
    assert back.size and res.t[back[0]] < t1 + 0.2, "estimates sent valid again"
    slowed = res.truth["vx"][np.argmin(np.abs(res.t - t0))] - res.truth["vx"][back[0]]
    assert slowed > 2.5  # [m/s] the outage's speed change
    soon = (res.t >= res.t[back[0]] + 0.1) & (res.t < 3.3)
    err = np.abs(res.est["vx"][soon] - res.truth["vx"][soon])
    assert err.max() < 0.15, f"Vx still {err.max():.2f} m/s off after the outage"
    for w in ("FL", "FR", "RL", "RR"):
        fx = np.abs(res.est[f"fx_{w}"][soon] - res.truth[f"fx_{w}"][soon])
        assert np.nanmax(fx) < 1500.0, f"Fx_{w} {np.nanmax(fx):.0f} N off after the outage"
