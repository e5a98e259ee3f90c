"""Fixtures of the sensor / broadcaster / ``vecu plant`` tests: virtual bus pairs that are
always shut down, and a driver that feeds a suite with a synthetic truth vector."""

from __future__ import annotations

import uuid
from collections.abc import Callable

import can
import numpy as np
import pytest

from vecu.plant import truth as T
from vecu.plant.sensors import SensorSuite

STEP_NS = 1_000_000  # [ns] synthetic plant step
SAMPLE_NS = 10_000_000  # [ns] 100 Hz frames


@pytest.fixture(autouse=True)
def no_leaked_virtual_channel():
    """Fail a test that leaves a virtual bus open (python-can's own test suite does this)."""
    from can.interfaces import virtual

    before = set(virtual.channels)
    yield
    leaked = set(virtual.channels) - before
    assert not leaked, f"virtual bus channel(s) left open: {sorted(leaked)}"


@pytest.fixture
def virtual_pair():
    """(tx, rx) virtual buses on a fresh channel; tx keeps the simulated timestamps."""
    ch = f"test-{uuid.uuid4().hex}"
    tx = can.Bus(interface="virtual", channel=ch, preserve_timestamps=True)
    rx = can.Bus(interface="virtual", channel=ch)
    try:
        yield tx, rx, ch
    finally:
        tx.shutdown()
        rx.shutdown()


def drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (m := bus.recv(0)) is not None:
        out.append(m)
    return out


@pytest.fixture
def drain_bus():
    return drain


TruthFn = Callable[[float, np.ndarray], None]


def run_suite(
    suite: SensorSuite, fill: TruthFn, t_end_s: float, step_ns: int = STEP_NS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feed ``suite`` a truth vector ``fill(t, truth)`` at every plant step; sample at every
    10 ms. Returns (sample times [ns], measurements (n, N_MEAS), truth at the samples)."""
    tr = T.new_truth()
    times, meas, truths = [], [], []
    n_steps = round(t_end_s * 1e9 / step_ns)
    for k in range(n_steps + 1):
        t = k * step_ns
        fill(t * 1e-9, tr)
        suite.on_plant_step(tr, t)
        if t % SAMPLE_NS == 0:
            times.append(t)
            meas.append(suite.sample(t).copy())
            truths.append(tr.copy())
    return np.array(times), np.array(meas), np.array(truths)


@pytest.fixture
def drive():
    return run_suite


def constant_turn(vx: float = 20.0, radius: float = 100.0, r_wheel: float = 0.3) -> TruthFn:
    """A steady left turn: constant speed, yaw rate vx / radius, ay = vx^2 / radius."""

    def fill(t: float, tr: np.ndarray) -> None:
        r = vx / radius
        tr[T.VX] = vx
        tr[T.YAW_RATE] = r
        tr[T.YAW] = r * t
        tr[T.AY] = vx * r
        tr[T.SWA] = 0.6
        tr[T.ROLL] = 0.02
        tr[T.OMEGA : T.OMEGA + 4] = vx / r_wheel
        tr[T.FZ : T.FZ + 4] = 4000.0

    return fill


@pytest.fixture
def turn():
    return constant_turn


def braking_ramp(omega0: float = 60.0, decel: float = 30.0, t0: float = 0.2) -> TruthFn:
    """Wheels at omega0 [rad/s], braking at decel [rad/s^2] from t0 [s] down to standstill."""

    def fill(t: float, tr: np.ndarray) -> None:
        w = omega0 if t < t0 else max(0.0, omega0 - decel * (t - t0))
        tr[T.OMEGA : T.OMEGA + 4] = w
        tr[T.VX] = 0.3 * w
        tr[T.AX] = -0.3 * decel if 0.0 < w < omega0 else 0.0

    return fill


@pytest.fixture
def ramp():
    return braking_ramp
