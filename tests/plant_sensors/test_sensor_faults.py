"""Sensor faults (``plant.sensors.faults``): each kind against the fault-free suite, same seed.

A suite with faults and one without are fed the same synthetic truth (realistic sensors,
seed 3, 1 ms plant steps, 100 Hz samples). Pass criteria: before onset and from ``end`` on the
samples are bit-identical to the fault-free ones; inside the window each kind is exactly its
documented transformation of the fault-free sample (restated here, not imported); faults
compose in the order given; the catalogue's cases are valid single faults at 2 s (the files,
their mistakes and the commands: ``test_sensor_fault_files.py``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vecu.plant import truth as T
from vecu.plant.sensors import SensorConfig, SensorFault, SensorSuite, catalogue
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.faults import FaultInjector

FL, FR, RL, RR = range(4)
T_END = 3.0  # [s] of synthetic truth
ON, OFF = 1.0, 2.0  # [s] window of the faults below


def varying(t: float, tr: np.ndarray) -> None:
    """Every sensed value moves; the wheels differ; RL stands still (quality not available)."""
    vx = 20.0 + t
    tr[T.VX] = vx
    tr[T.YAW_RATE] = 0.2 * math.sin(t)
    tr[T.AX] = 1.0 + 0.5 * math.sin(3.0 * t)
    tr[T.AY] = 2.0 * math.cos(t)
    tr[T.SWA] = 0.3 * math.sin(2.0 * t)
    for k in range(4):
        tr[T.OMEGA + k] = vx / 0.3 * (1.0 + 0.01 * k)
    tr[T.OMEGA + RL] = 0.0


@pytest.fixture(scope="module")
def base():
    """(sample times [s], fault-free samples) of the realistic suite, seed 3."""
    return _samples(())


def _samples(faults: tuple[SensorFault, ...]) -> tuple[np.ndarray, np.ndarray]:
    suite = SensorSuite(dataclasses.replace(SensorConfig.realistic(), faults=faults), seed=3)
    tr, out = T.new_truth(), []
    for k in range(round(T_END * 1000) + 1):  # 1 ms plant steps
        t_ns = k * 1_000_000
        varying(t_ns * 1e-9, tr)
        suite.on_plant_step(tr, t_ns)
        if t_ns % 10_000_000 == 0:
            out.append(suite.sample(t_ns).copy())
    m = np.array(out)
    return np.arange(m.shape[0]) * 0.01, m


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


def _scaled(slots, factor):
    def fn(b, t, i):
        e = b.copy()
        e[:, slots] *= factor
        return e

    return fn


def _added(slot, add):
    def fn(b, t, i):
        e = b.copy()
        e[:, slot] += add
        return e

    return fn


def _held(slots):
    def fn(b, t, i):
        e = b.copy()
        e[:, slots] = b[i[0], slots]  # the first sample at or after onset
        return e

    return fn


def _drift(b, t, i):
    e = b.copy()
    e[:, S.WS + RR] *= 1.0 + 0.05 * (t - ON)
    return e


def _swap(b, t, i):
    e = b.copy()
    for off in (S.WS, S.WS_QUALITY):
        e[:, [off + FL, off + RL]] = b[:, [off + RL, off + FL]]
    return e


def _rotated(b, t, i):
    a = math.radians(30.0)
    e = b.copy()
    e[:, S.AX] = b[:, S.AX] * math.cos(a) + b[:, S.AY] * math.sin(a)
    e[:, S.AY] = -b[:, S.AX] * math.sin(a) + b[:, S.AY] * math.cos(a)
    return e


WS_FR_RR = [S.WS + FR, S.WS + RR]
CASES = {  # fault (window [ON, OFF)) -> expected samples in the window from the fault-free ones
    "wheel_scale": (SensorFault("wheel_scale", ("FR", "RR"), 0.03), _scaled(WS_FR_RR, 1.03)),
    "wheel_drift": (SensorFault("wheel_drift", ("RR",), 0.05), _drift),
    "wheel_swap": (SensorFault("wheel_swap", ("FL", "RL")), _swap),
    "wheel_stuck": (SensorFault("wheel_stuck", ("FL", "FR")), _held([S.WS + FL, S.WS + FR])),
    "steer_offset": (SensorFault("steer_offset", size=5.0), _added(S.SWA, math.radians(5.0))),
    "steer_scale": (SensorFault("steer_scale", size=-0.2), _scaled([S.SWA], 0.8)),
    "steer_sign": (SensorFault("steer_sign"), _scaled([S.SWA], -1.0)),
    "gyro_stuck": (SensorFault("gyro_stuck"), _held([S.YAW_RATE])),
    "gyro_offset": (SensorFault("gyro_offset", size=0.05), _added(S.YAW_RATE, 0.05)),
    "gyro_scale": (SensorFault("gyro_scale", size=0.1), _scaled([S.YAW_RATE], 1.1)),
    "ax_sign": (SensorFault("ax_sign"), _scaled([S.AX], -1.0)),
    "ay_sign": (SensorFault("ay_sign"), _scaled([S.AY], -1.0)),
    "ax_offset": (SensorFault("ax_offset", size=-1.5), _added(S.AX, -1.5)),
    "ay_offset": (SensorFault("ay_offset", size=2.0), _added(S.AY, 2.0)),
    "imu_yaw": (SensorFault("imu_yaw", size=30.0), _rotated),
}


@pytest.mark.parametrize("kind", list(CASES))
def test_kind_is_its_transformation_inside_the_window_only(base, kind):
    fault, expect = CASES[kind]
    t, b = base
    _, m = _samples((dataclasses.replace(fault, onset=ON, end=OFF),))
    before, inside, after = t < ON - 1e-9, (t > ON - 1e-9) & (t < OFF - 1e-9), t > OFF - 1e-9
    assert _same(m[before], b[before]) and _same(m[after], b[after])
    i = np.flatnonzero(inside)
    e = expect(b[inside], t[inside], i - i[0])
    assert not _same(m[inside], b[inside]), "the fault changes something"
    np.testing.assert_allclose(m[inside], e, rtol=1e-12, atol=1e-12)


def test_stuck_and_spike_start_at_the_first_sample_at_or_after_onset(base):
    _, b = base
    onset = 1.005  # between two samples: the first affected is the one at 1.01 s
    stuck = SensorFault("gyro_stuck", onset=onset), SensorFault("wheel_stuck", ("FR",), onset=0.5)
    _, m = _samples(stuck)
    k, j = round(1.01 / 0.01), round(0.5 / 0.01)
    assert _same(m[:j], b[:j]) and _same(m[:k, S.AX :], b[:k, S.AX :])
    assert (m[k:, S.YAW_RATE] == b[k, S.YAW_RATE]).all() and b[k, S.YAW_RATE] != b[-1, S.YAW_RATE]
    assert (m[j:, S.WS + FR] == b[j, S.WS + FR]).all() and len(set(b[j:, S.WS + FR])) > 100
    assert (m[:, S.WS_QUALITY + FR] == b[:, S.WS_QUALITY + FR]).all()  # quality unchanged

    _, m = _samples((SensorFault("gyro_spike", size=1.0, onset=onset, cycles=3),))
    d = m[:, S.YAW_RATE] - b[:, S.YAW_RATE]
    assert np.flatnonzero(d).tolist() == [k, k + 1, k + 2]
    np.testing.assert_allclose(d[k : k + 3], 1.0, rtol=1e-12)
    _, m = _samples((SensorFault("gyro_spike", size=-2.0, onset=onset),))  # default: 1 sample
    assert np.flatnonzero(m[:, S.YAW_RATE] != b[:, S.YAW_RATE]).tolist() == [k]


@pytest.mark.parametrize(
    ("sender", "lo", "hi"),
    [("abs", S.WS, S.WS_QUALITY + 4), ("imu", S.AX, S.IMU_QUALITY + 1), ("sas", S.SWA, S.N_MEAS)],
)
def test_delay_reports_a_senders_slots_cycles_samples_late(base, sender, lo, hi):
    _, b = base
    lag, k0, k1 = 3, round(ON / 0.01), round(OFF / 0.01)
    _, m = _samples((SensorFault("delay", onset=ON, end=OFF, cycles=lag, sender=sender),))
    own = np.zeros(S.N_MEAS, dtype=bool)
    own[lo:hi] = True
    assert _same(m[:, ~own], b[:, ~own])  # the other senders untouched
    assert _same(m[:k0], b[:k0]) and _same(m[k1:], b[k1:])
    assert _same(m[k0:k1, lo:hi], b[k0 - lag : k1 - lag, lo:hi])  # values and qualities
    # from the run's start: the oldest kept sample until `lag` samples exist
    _, m = _samples((SensorFault("delay", cycles=lag, sender=sender),))
    assert _same(m[: lag + 1, lo:hi], np.repeat(b[:1, lo:hi], lag + 1, axis=0))
    assert _same(m[lag:, lo:hi], b[:-lag, lo:hi])


def test_faults_compose_in_the_order_given(base):
    _, b = base
    ofs, sc = SensorFault("steer_offset", size=10.0), SensorFault("steer_scale", size=0.5)
    _, m1 = _samples((ofs, sc))
    _, m2 = _samples((sc, ofs))
    a = math.radians(10.0)
    np.testing.assert_allclose(m1[:, S.SWA], (b[:, S.SWA] + a) * 1.5, rtol=1e-12)
    np.testing.assert_allclose(m2[:, S.SWA], b[:, S.SWA] * 1.5 + a, rtol=1e-12)
    # a delay after a scale delays the scaled value
    scale, delay = SensorFault("gyro_scale", size=0.5), SensorFault("delay", cycles=2, sender="imu")
    _, m = _samples((scale, delay))
    np.testing.assert_allclose(m[2:, S.YAW_RATE], 1.5 * b[:-2, S.YAW_RATE], rtol=1e-12)


def test_fault_free_path_is_bit_identical(base):
    """No faults: no injector at all; faults not yet due: the very same samples (no random
    draw, no state of the sensor models touched)."""
    assert SensorSuite(SensorConfig.realistic()).faults is None
    _, b = base
    _, plain = _samples(())
    assert _same(plain, b)
    late = tuple(dataclasses.replace(f, onset=T_END + 1.0) for f, _ in CASES.values())
    late += (SensorFault("delay", onset=T_END + 1.0, cycles=5, sender="abs"),)
    _, m = _samples(late)
    assert _same(m, b)


def test_injector_alone_alters_in_place():
    inj = FaultInjector((SensorFault("ax_offset", size=1.0, onset=0.5),))
    m = S.new_measurement()
    m[S.AX] = 2.0
    inj.apply(499_999_999, m)
    assert m[S.AX] == 2.0
    inj.apply(500_000_000, m)
    assert m[S.AX] == 3.0


def test_catalogue_names_valid_single_faults_at_2s():
    cat = catalogue()
    for name in ("wheel_scale_RR_0.5pct", "wheel_scale_RR_10pct", "wheel_scale_rear_3pct",
                 "wheel_scale_all_3pct", "wheel_drift_RR", "wheel_swap_FL_RL", "wheel_stuck_FL",
                 "steer_offset_0.5deg", "steer_offset_5deg", "steer_sign", "gyro_spike_1rad",
                 "gyro_offset_5deg", "imu_yaw_5deg", "delay_imu_1", "delay_sas_1",
                 "delay_abs_1"):  # fmt: skip
        assert name in cat
    assert cat["wheel_scale_RR_1.5pct"] == (SensorFault("wheel_scale", ("RR",), 0.015, 2.0),)
    assert cat["wheel_scale_rear_3pct"][0].wheels == ("RL", "RR")
    assert cat["gyro_offset_5deg"][0].size == pytest.approx(math.radians(5.0))
    for faults in cat.values():
        assert len(faults) == 1 and faults[0].onset == 2.0
        FaultInjector(faults)  # each one valid


# -- the TOML file ---------------------------------------------------------------------------
