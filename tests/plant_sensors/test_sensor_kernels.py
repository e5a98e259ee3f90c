"""The compiled sensor suite, encoder batch and broadcaster schedule (issue 25) against the
Python before them (``reference_sensors``), bit for bit; and each kernel as Python."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.plant_sensors.conftest import braking_ramp, constant_turn
from tests.plant_sensors.reference_sensors import (
    ReferenceSchedule,
    ReferenceSuite,
    wrap_yaw,
)
from vecu import dbc
from vecu.plant import truth as T
from vecu.plant.broadcaster import Broadcaster, due_entries, truth_values
from vecu.plant.contract.encoder import Encoder
from vecu.plant.sensors import SensorFault, SensorSuite
from vecu.plant.sensors.config import PRESETS, SasConfig
from vecu.plant.sensors.imu import imu_sample
from vecu.plant.sensors.sas import sas_sample
from vecu.plant.sensors.suite import suite_sample, suite_step

STEP_NS, SAMPLE_NS = 1_000_000, 10_000_000


def _configs():
    faulty = dataclasses.replace(
        PRESETS["realistic"](),
        faults=(SensorFault("wheel_stuck", ("RL",), onset=0.3), SensorFault("delay", onset=0.2,
                cycles=2, sender="imu")),
    )  # fmt: skip
    coarse = dataclasses.replace(PRESETS["realistic"](), sas=SasConfig(resolution=0.0017))
    return {**{k: f() for k, f in PRESETS.items()}, "faulty": faulty, "coarse_sas": coarse}


def _wobble(t: float, tr: np.ndarray) -> None:
    """A turn with roll and pitch, wheels at different speeds, one reversing."""
    constant_turn(vx=15.0, radius=60.0)(t, tr)
    tr[T.PITCH] = 0.03 * math.sin(3.0 * t)
    tr[T.SWA] = 0.4 * math.sin(2.0 * t)
    tr[T.OMEGA : T.OMEGA + 4] = (50.0 + 10.0 * t, 48.0, 30.0 * math.cos(4.0 * t), 0.0)


@pytest.mark.parametrize("config", sorted(_configs()))
@pytest.mark.parametrize("attach", [True, False])
def test_suite_is_the_former_python(config, attach):
    cfg = _configs()[config]
    new, old = SensorSuite(cfg, seed=11), SensorSuite(cfg, seed=11)
    ref = ReferenceSuite(old)
    tr = T.new_truth()
    for fill in (_wobble, braking_ramp(omega0=40.0, decel=60.0)):
        for k in range(0 if attach else 1, 1200):  # attach: the first step at t = 0
            t = k * STEP_NS
            fill(t * 1e-9, tr)
            new.on_plant_step(tr, t)
            ref.on_plant_step(tr, t)
            if t % SAMPLE_NS == 0:
                a, b = new.sample(t).tobytes(), ref.sample(t).tobytes()
                assert a == b, (config, t)
        a, b = new.abs, old.abs
        for x, y in ((a.phi, b.phi), (a.ring, b.ring), (a.count, b.count), (a.head, b.head)):
            assert x.tobytes() == y.tobytes()
        assert new.truth.tobytes() == old.truth.tobytes() and new.t_step_ns == ref.t_step


def test_suite_kernels_run_as_python():
    suite = SensorSuite(seed=2)
    tr = T.new_truth()
    twin = SensorSuite(seed=2)
    for k in range(300):
        _wobble(k * 1e-3, tr)
        suite_step(tr, k * STEP_NS, *suite.step_hook())
        suite_step.py_func(tr, k * STEP_NS, *twin.step_hook())
    assert suite.abs.ring.tobytes() == twin.abs.ring.tobytes()
    for s in (suite, twin):
        s.imu.draw()
        s.sas.draw()
    a, c = suite.abs, suite.cfg.abs
    args = (a.ring, a.head, a.count, a.pitch, c.window_ns, c.degraded_age_ns, c.timeout_ns,
            c.timer_res_ns)  # fmt: skip
    m1, m2 = suite.meas.copy(), suite.meas.copy()
    n1 = (*suite.imu.kernel_args()[:2], suite.imu.noise.copy(), *suite.imu.kernel_args()[3:])
    n2 = (*suite.imu.kernel_args()[:2], suite.imu.noise.copy(), *suite.imu.kernel_args()[3:])
    t = 299 * STEP_NS
    suite_sample(t, suite.truth, suite.t_step, True, *args, *n1, *suite.sas.kernel_args(), m1)
    suite_sample.py_func(t, suite.truth, suite.t_step, True, *args, *n2,
                         *suite.sas.kernel_args(), m2)  # fmt: skip
    assert m1.tobytes() == m2.tobytes()
    outs = []
    for fn in (imu_sample, imu_sample.py_func):
        out, noise = np.zeros(14), np.ones(3)
        fn(tr, suite.imu.bias, suite.imu.sigma, noise, True, True, out)
        outs.append(out.tobytes() + noise.tobytes())
    assert outs[0] == outs[1]
    o1, o2 = np.zeros(14), np.zeros(14)
    sas_sample(tr, 0.01, 0.002, np.array([0.3]), o1)
    sas_sample.py_func(tr, 0.01, 0.002, np.array([0.3]), o2)
    assert o1.tobytes() == o2.tobytes()


@pytest.mark.parametrize("contract", [dbc.INPUTS, dbc.TRUTH])
def test_encode_many_is_encode_one_by_one(contract):
    rng = np.random.default_rng(5)
    one, many = Encoder.from_dbc(dbc.path(contract)), Encoder.from_dbc(dbc.path(contract))
    n = len(one.message_names)
    mis = np.zeros(n, dtype=np.int64)
    for _ in range(40):
        v = rng.normal(0.0, 1.0, one.values.shape) * rng.choice([1.0, 1e2, 1e5], one.values.shape)
        v[rng.random(v.shape) < 0.1] = np.nan
        one.values[:] = many.values[:] = v
        pick = rng.permutation(n)[: rng.integers(0, n + 1)]
        mis[: len(pick)] = pick
        many.encode_many(mis, len(pick))
        for mi in pick:
            one.encode(int(mi))
        assert [bytes(f) for f in one.frames] == [bytes(f) for f in many.frames]
        assert one.counters.tolist() == many.counters.tolist()
        assert one.saturations.tolist() == many.saturations.tolist()
    hdr = [h for h in many.headers if h is not None]
    assert hdr and all(h.counter == many.counters[i] for i, h in enumerate(many.headers) if h)


def test_schedule_is_the_former_python():
    rng = np.random.default_rng(9)
    for _ in range(30):
        n = int(rng.integers(1, 14))
        cycle = rng.choice([5, 10, 20, 50, 100], n).astype(np.int64) * 1_000_000
        phase = np.array([int(rng.integers(0, c // 1_000_000)) * 1_000_000 for c in cycle])
        ref = ReferenceSchedule(cycle.tolist(), phase.tolist())
        next_k, st, sent = np.zeros(n, np.int64), np.zeros(4, np.int64), np.zeros(n, np.int64)
        due, mis, mis2 = (np.zeros(n, np.int64) for _ in range(3))
        is_input = rng.random(n) < 0.5
        t = 0
        for _ in range(200):
            t += int(rng.choice([1, 5, 10, 37, 120])) * 1_000_000
            want = ref.due(t)
            fn = due_entries if rng.random() < 0.8 else due_entries.py_func
            nd = fn(t, next_k, cycle, phase, is_input, np.arange(n), due, mis, mis2, sent, st)
            assert due[:nd].tolist() == want and next_k.tolist() == ref.next_k
            assert st[2] == ref.skipped and st[3] == ref.next_due_ns()
            assert st[0] == sum(is_input[want]) and st[1] == len(want) - st[0]


def test_truth_values_split_the_yaw_as_before():
    enc = Encoder.from_dbc(dbc.path(dbc.TRUTH))
    b = Broadcaster(_NoBus(), SensorSuite(), Encoder.from_dbc(dbc.path(dbc.INPUTS)), enc)
    args = (b._tr_dst, None, b._tr_src, b._yaw_slot, b._turns_slot)
    tr = T.new_truth()
    for yaw in (0.0, -0.0, math.pi, -math.pi, 7.5, -123.4, 1e12, math.inf, math.nan, 3e-310):
        tr[T.YAW] = yaw
        for fn in (truth_values, truth_values.py_func):
            fn(enc.values, args[0], tr, *args[2:])
            got = (enc.values[b._yaw_slot], enc.values[b._turns_slot])
            want = wrap_yaw(yaw)
            assert np.array(got).tobytes() == np.array(want).tobytes(), yaw
    b.bus.shutdown()


class _NoBus:
    def send(self, msg, timeout=None):
        pass

    def shutdown(self):
        pass
