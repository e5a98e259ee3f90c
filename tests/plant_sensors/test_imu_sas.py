"""IMU (noise, bias, gravity of roll and pitch) and steering-angle sensor."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vecu.plant import truth as T
from vecu.plant.sensors import ImuConfig, SasConfig, SensorConfig, SensorSuite
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.imu import G

QUIET = dict(
    sigma_ax=0.0,
    sigma_ay=0.0,
    sigma_yaw_rate=0.0,
    bias_sigma_ax=0.0,
    bias_sigma_ay=0.0,
    bias_sigma_yaw_rate=0.0,
)


def _imu_suite(seed=0, **kw) -> SensorSuite:
    return SensorSuite(SensorConfig(imu=ImuConfig(**{**QUIET, "gravity": False, **kw})), seed)


def _sample(suite: SensorSuite, **truth) -> np.ndarray:
    tr = T.new_truth()
    for k, v in truth.items():
        tr[getattr(T, k.upper())] = v
    suite.on_plant_step(tr, 0)
    return suite.sample(0).copy()


def test_noise_variance_matches_sigma():
    sig = (0.05, 0.08, 0.002)
    suite = _imu_suite(seed=5, sigma_ax=sig[0], sigma_ay=sig[1], sigma_yaw_rate=sig[2])
    tr = T.new_truth()
    tr[T.AX], tr[T.AY], tr[T.YAW_RATE] = 1.0, -2.0, 0.3
    suite.on_plant_step(tr, 0)
    n = 20_000
    x = np.array([suite.sample(k * 10_000_000)[[S.AX, S.AY, S.YAW_RATE]] for k in range(n)])
    x -= (1.0, -2.0, 0.3)
    # sample variance: relative sd sqrt(2 / n) = 1 %; allow 5 sd
    ratio = x.var(axis=0, ddof=1) / np.square(sig)
    assert np.all(np.abs(ratio - 1.0) < 5 * math.sqrt(2 / n))
    assert np.all(np.abs(x.mean(axis=0)) < 5 * np.array(sig) / math.sqrt(n))  # no bias
    # white: no lag-1 correlation
    for j in range(3):
        assert abs(np.corrcoef(x[1:, j], x[:-1, j])[0, 1]) < 5 / math.sqrt(n)


def test_bias_is_constant_seeded_and_switchable():
    kw = dict(bias_sigma_ax=0.1, bias_sigma_ay=0.1, bias_sigma_yaw_rate=0.01)
    a, b, c = _imu_suite(1, **kw), _imu_suite(1, **kw), _imu_suite(2, **kw)
    np.testing.assert_array_equal(a.imu.bias, b.imu.bias)
    assert not np.array_equal(a.imu.bias, c.imu.bias)
    assert np.all(a.imu.bias != 0.0)
    imu = [S.AX, S.AY, S.YAW_RATE]
    m1 = _sample(a, ax=1.0, ay=2.0, yaw_rate=0.1)
    m2 = _sample(a, ax=1.0, ay=2.0, yaw_rate=0.1)
    np.testing.assert_array_equal(m1[imu], m2[imu])  # constant, no noise
    assert m1[S.AX] == 1.0 + a.imu.bias[0]
    assert m1[S.AY] == 2.0 + a.imu.bias[1]
    assert m1[S.YAW_RATE] == 0.1 + a.imu.bias[2]
    off = SensorSuite(SensorConfig(imu=ImuConfig(enabled=False, **kw)), 1)
    m = _sample(off, ax=1.0, ay=2.0, yaw_rate=0.1, pitch=0.1, roll=0.1)
    assert (m[S.AX], m[S.AY], m[S.YAW_RATE]) == (1.0, 2.0, 0.1)  # ideal when off


def test_gravity_signs_iso_pitch_nose_down_and_roll_right_side_down():
    suite = _imu_suite(gravity=True)
    # parked nose down (ISO pitch > 0): the brakes hold the car back -> negative ax reading
    m = _sample(suite, pitch=0.05)
    assert m[S.AX] == pytest.approx(-G * math.sin(0.05))
    assert m[S.AY] == pytest.approx(0.0)
    # right side down (ISO roll > 0, the body roll of a left turn): positive ay reading
    m = _sample(suite, roll=0.04)
    assert m[S.AY] == pytest.approx(G * math.sin(0.04))
    # braking (ax < 0) with nose-down dive: the gravity term adds to the deceleration reading
    m = _sample(suite, ax=-5.0, pitch=0.02)
    assert m[S.AX] == pytest.approx(-5.0 * math.cos(0.02) - G * math.sin(0.02))
    assert m[S.AX] < -5.0
    # left turn with body roll: the roll term adds to the cornering reading; gyro tilt
    th, ph = 0.01, 0.03
    m = _sample(suite, ax=1.0, ay=4.0, yaw_rate=0.2, roll=ph, pitch=th)
    assert m[S.AY] == pytest.approx(
        math.cos(ph) * 4.0 + math.sin(ph) * (math.sin(th) * 1.0 + math.cos(th) * G)
    )
    assert m[S.AY] > 4.0
    assert m[S.YAW_RATE] == pytest.approx(0.2 * math.cos(ph) * math.cos(th))
    # off: kinematic only
    m = _sample(_imu_suite(gravity=False), ay=4.0, roll=ph, pitch=th)
    assert m[S.AX] == 0.0 and m[S.AY] == 4.0


def test_samples_hold_the_last_plant_step():
    """A sample at t reads the truth of the last plant step at or before t (100 Hz)."""
    suite = _imu_suite()
    tr = T.new_truth()
    got = []
    for k in range(100):  # 1 ms plant steps, ax = step index
        tr[T.AX] = float(k)
        suite.on_plant_step(tr, k * 1_000_000)
        if k % 10 == 0:
            got.append(suite.sample(k * 1_000_000)[S.AX])
    assert got == [float(k) for k in range(0, 100, 10)]
    assert suite.samples == 10


def test_steering_sensor_noise_resolution_and_ideal():
    quant = SensorSuite(SensorConfig(sas=SasConfig(sigma=0.0, resolution=math.radians(0.1))))
    v = _sample(quant, swa=0.123456)[S.SWA]
    assert v == pytest.approx(round(0.123456 / math.radians(0.1)) * math.radians(0.1))
    ideal = SensorSuite(SensorConfig(sas=SasConfig(enabled=False, sigma=1.0, resolution=1.0)))
    assert _sample(ideal, swa=-0.321)[S.SWA] == -0.321
    noisy = SensorSuite(SensorConfig(sas=SasConfig(sigma=0.01)), seed=4)
    tr = T.new_truth()
    tr[T.SWA] = 0.5
    noisy.on_plant_step(tr, 0)
    x = np.array([noisy.sample(0)[S.SWA] for _ in range(5000)]) - 0.5
    assert abs(x.std(ddof=1) / 0.01 - 1.0) < 5 * math.sqrt(2 / 5000)
    assert noisy.meas[S.SAS_QUALITY] == S.Q_OK


def test_all_sensors_same_seed_bit_identical(drive, turn):
    a = drive(SensorSuite(SensorConfig.realistic(), 11), turn(), 1.0)[1]
    b = drive(SensorSuite(SensorConfig.realistic(), 11), turn(), 1.0)[1]
    c = drive(SensorSuite(SensorConfig.realistic(), 12), turn(), 1.0)[1]
    np.testing.assert_array_equal(a, b)
    for slot in (S.AX, S.AY, S.YAW_RATE, S.SWA):
        assert not np.array_equal(a[:, slot], c[:, slot])
