"""ABS toothed-wheel sensor: edge timing, pitch-error ripple, quality, seeding."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vecu.plant import truth as T
from vecu.plant.sensors import AbsConfig, SensorConfig, SensorSuite
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.abs_wheel import abs_advance

LSB = 0.01  # [rad/s] DBC resolution of WS_*


def _cfg(**abs_kw) -> SensorConfig:
    return SensorConfig(abs=AbsConfig(**abs_kw))


def _const(omega):
    def fill(t, tr):
        tr[T.OMEGA : T.OMEGA + 4] = omega

    return fill


def test_constant_speed_without_pitch_error_matches_truth(drive):
    omega = 66.6667  # [rad/s] 20 m/s on a 0.3 m wheel
    suite = SensorSuite(_cfg(pitch_error=0.0), seed=1)
    _, m, _ = drive(suite, _const(omega), 1.0)
    ws = m[2:, S.WS : S.WS + 4]  # from the second window on
    # 1 us capture timer over a ~9 ms span: error <= omega * 1e-6 / 9e-3 = 0.0074 rad/s
    assert np.max(np.abs(ws - omega)) < 0.01
    assert np.all(m[2:, S.WS_QUALITY : S.WS_QUALITY + 4] == S.Q_OK)


def test_first_sample_is_not_available(drive):
    suite = SensorSuite(_cfg(), seed=1)
    _, m, _ = drive(suite, _const(50.0), 0.0)
    assert np.all(np.isnan(m[0, S.WS : S.WS + 4]))
    assert np.all(m[0, S.WS_QUALITY : S.WS_QUALITY + 4] == S.Q_NOT_AVAILABLE)


def test_pitch_error_is_a_ripple_at_the_wheel_rotation_period(drive):
    omega = 2 * math.pi / 0.1  # one revolution per 10 samples
    rip = SensorSuite(_cfg(pitch_error=0.01), seed=3)
    _, m, _ = drive(rip, _const(omega), 2.0)
    flat = SensorSuite(_cfg(pitch_error=0.0), seed=3)
    _, m0, _ = drive(flat, _const(omega), 2.0)
    ws = m[5:, S.WS]
    ws0 = m0[5:, S.WS]
    # visible: many LSB of ripple with the error, almost none without
    assert np.std(ws) > 10 * LSB
    assert np.std(ws0) < 0.5 * LSB
    # periodic with the revolution (same teeth in the window every 10 samples), up to a
    # couple of capture-timer ticks
    assert np.max(np.abs(ws[10:] - ws[:-10])) < 0.02
    assert np.std(ws[10:] - ws[:-10]) < 0.1 * np.std(ws)
    # over whole revolutions the tooth errors cancel: the mean is the true speed
    assert abs(np.mean(ws[:150]) - omega) < 0.05
    # every wheel has its own teeth (fixed per wheel, drawn from the seed)
    assert not np.allclose(m[5:, S.WS], m[5:, S.WS + 1])


def test_braking_ramp_tracks_truth_then_not_available_at_standstill(drive, ramp):
    decel = 30.0  # [rad/s^2]
    cfg = _cfg(pitch_error=0.0)
    suite = SensorSuite(cfg, seed=0)
    times, m, tr = drive(suite, ramp(omega0=60.0, decel=decel, t0=0.2), 2.6)
    ws = m[:, S.WS]
    q = m[:, S.WS_QUALITY]
    true = tr[:, T.OMEGA]
    moving = (true > 15.0) & (times > 0.05e9)  # at least 2 edges per window
    # the period measurement is the mean speed between the first and the last edge of the
    # window: it lags the sample instant by at most window/2 + one tooth period
    err = np.abs(ws[moving] - true[moving])
    lag = 0.01 / 2 + (2 * math.pi / 48) / true[moving]  # [s]
    assert np.all(err < decel * lag + 0.01)
    assert np.median(err) < decel * 0.01
    assert np.all(q[moving] == S.Q_OK)
    # slow wheel (period longer than the window) -> degraded, then standstill -> n/a, NaN
    assert S.Q_DEGRADED in q
    t_stop = 0.2 + 60.0 / decel
    stopped = times > (t_stop + cfg.abs.timeout_ns * 1e-9 + 0.02) * 1e9
    assert np.all(q[stopped] == S.Q_NOT_AVAILABLE)
    assert np.all(np.isnan(ws[stopped]))
    # before it gives up the estimate falls towards zero (capped at pitch / time since edge)
    valid = ~np.isnan(ws) & (times > t_stop * 1e9)
    assert np.all(np.diff(ws[valid]) <= 1e-12)
    assert ws[valid][-1] < 1.05 * (2 * math.pi / 48) / (cfg.abs.timeout_ns * 1e-9)


def test_reversing_wheel_reads_unsigned_speed(drive):
    suite = SensorSuite(_cfg(pitch_error=0.0), seed=2)
    _, m, _ = drive(suite, _const(-40.0), 0.5)
    assert np.max(np.abs(m[2:, S.WS : S.WS + 4] - 40.0)) < 0.01


def test_off_is_ideal_unsigned_truth(drive, ramp):
    suite = SensorSuite(SensorConfig(abs=AbsConfig(enabled=False)), seed=0)
    _, m, tr = drive(suite, ramp(), 2.6)
    np.testing.assert_array_equal(m[:, S.WS : S.WS + 4], np.abs(tr[:, T.OMEGA : T.OMEGA + 4]))
    assert np.all(m[:, S.WS_QUALITY : S.WS_QUALITY + 4] == S.Q_OK)


def test_same_seed_same_samples_bit_for_bit(drive, ramp):
    runs = []
    for seed in (7, 7, 8):
        suite = SensorSuite(SensorConfig.realistic(), seed=seed)
        runs.append(drive(suite, ramp(), 1.0)[1])
    np.testing.assert_array_equal(runs[0], runs[1])  # NaN == NaN here
    assert not np.array_equal(runs[0][5:], runs[2][5:])


def test_compiled_kernel_equals_pure_python():
    rng = np.random.default_rng(0)
    teeth, ring = 48, 64
    bounds = np.arange(teeth)[None, :] * (2 * math.pi / teeth) + rng.normal(0, 1e-3, (4, teeth))
    states = []
    for fn in (abs_advance, abs_advance.py_func):
        st = [
            np.full(4, 0.05),
            np.zeros(4),
            np.ones(4, np.int64),
            np.zeros((4, ring), np.int64),
            np.zeros(4, np.int64),
            np.zeros(4, np.int64),
        ]
        omega = np.array([10.0, -20.0, 300.0, np.nan])
        for k in range(200):
            fn(*st, bounds, omega, k * 1_000_000, (k + 1) * 1_000_000, 1000)
        states.append(st)
    for a, b in zip(*states, strict=True):
        np.testing.assert_array_equal(a, b)
    assert states[0][5][3] == 0  # a NaN wheel speed latches nothing


@settings(max_examples=40, deadline=None)
@given(
    omega=st.floats(15.0, 650.0),
    step_ns=st.sampled_from([100_000, 250_000, 1_000_000]),
    seed=st.integers(0, 2**31),
)
def test_steady_wheel_error_is_bounded_by_the_timer(omega, step_ns, seed):
    """|e| <= omega * timer_res / (window / 3): with n edges in the window the span is
    (n - 1) periods >= max(one period, window - 2 periods) >= window / 3."""
    cfg = AbsConfig(pitch_error=0.0)
    suite = SensorSuite(SensorConfig(abs=cfg), seed=seed)
    tr = T.new_truth()
    tr[T.OMEGA : T.OMEGA + 4] = omega
    bound = omega * cfg.timer_res_ns / (cfg.window_ns / 3) + 1e-9
    for k in range(round(0.2e9 / step_ns) + 1):
        t = k * step_ns
        suite.on_plant_step(tr, t)
        if t % 10_000_000 == 0 and t >= 30_000_000:
            m = suite.sample(t)
            assert np.all(np.abs(m[S.WS : S.WS + 4] - omega) <= bound)
            assert np.all(m[S.WS_QUALITY : S.WS_QUALITY + 4] == S.Q_OK)
