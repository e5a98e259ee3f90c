"""The multi-body adapter reports the forces the package itself uses, in ISO 8855."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.models.base import Command, ModelRangeError
from vecu.plant.models.multibody import OMEGA, YAW_RATE, MultibodyModel
from vecu.plant.simulator import Simulation


@pytest.fixture(scope="module")
def turning_braking_mb():
    """An MB car turning left and braking, sampled at a few instants."""
    m = MultibodyModel(2, rolling_resistance=0.01)
    m.reset(20.0)
    cmd = Command()
    snapshots = []
    for i in range(1500):
        cmd.delta[:2] = min(i * 1e-3, 0.5) * 0.06
        cmd.swa = 16.0 * cmd.delta[0]
        if i >= 700:
            cmd.brake[:] = (400.0, 400.0, 200.0, 200.0)
        m.step(1e-3, cmd)
        if i % 300 == 299:
            snapshots.append((list(m.x), m.truth.copy()))
    return m, snapshots


def test_fx_is_the_packages_wheel_equation_force(turning_braking_mb):
    m, snaps = turning_braking_mb
    for x, tr in snaps:
        f = vehicle_dynamics_mb(list(x), (0.0, 0.0), m.p)  # no torque: Iw dw = -R Fx
        for k in range(4):
            fx = -m.wheel_inertia * f[OMEGA + k] / m.radius
            assert tr[T.FX + k] == pytest.approx(fx, rel=1e-9, abs=1e-6)


def test_fy_gives_the_packages_yaw_moment(turning_braking_mb):
    m, snaps = turning_braking_mb
    p = m.p
    assert p.I_xz_s == 0.0  # so that I_z dr/dt is the tire yaw moment alone
    pos = ((p.a, 0.5 * p.T_f), (p.a, -0.5 * p.T_f), (-p.b, 0.5 * p.T_r), (-p.b, -0.5 * p.T_r))
    for x, tr in snaps:
        f = vehicle_dynamics_mb(list(x), (0.0, 0.0), p)
        mz = 0.0
        for k, (xk, yk) in enumerate(pos):  # ISO: left wheels at y > 0
            d, fx, fy = tr[T.DELTA + k], tr[T.FX + k], tr[T.FY + k]
            mz += xk * (fx * math.sin(d) + fy * math.cos(d)) - yk * (
                fx * math.cos(d) - fy * math.sin(d)
            )
        assert -f[YAW_RATE] * p.I_z == pytest.approx(mz, rel=1e-9, abs=1e-6)  # SAE r -> ISO


def test_frame_conversion_left_turn_is_positive(turning_braking_mb):
    _, snaps = turning_braking_mb
    x, tr = snaps[-1]
    assert x[2] < 0 and tr[T.DELTA] > 0  # SAE steering right-positive, ISO left-positive
    assert x[5] < 0 and tr[T.YAW_RATE] > 0
    assert (
        tr[T.POS_Y] > 0
        and tr[T.AY] > 0
        and tr[T.SIDESLIP] == pytest.approx(math.atan2(tr[T.VY], tr[T.VX]))
    )


def test_reset_starts_settled():
    m = MultibodyModel(2, rolling_resistance=0.01)
    m.reset(15.0, yaw0=0.3)
    tr = m.truth
    assert tr[T.VX] == 15.0 and tr[T.YAW] == pytest.approx(0.3) and tr[T.POS_X] == 0.0
    assert np.allclose(tr[T.OMEGA : T.OMEGA + 4] * m.radius, 15.0, rtol=2e-3)
    assert tr[T.FZ : T.FZ + 4].sum() == pytest.approx(m.mass * 9.81, rel=1e-3)


def test_standstill_is_a_clear_error():
    m = MultibodyModel(2)
    m.reset(4.0)
    cmd = Command()
    cmd.brake[:] = 3000.0  # locks every wheel, the car stops within a second
    with pytest.raises(ModelRangeError, match="cannot simulate standstill"):
        for _ in range(3000):
            m.step(1e-3, cmd)


@pytest.mark.slow
def test_a_spin_is_a_clear_error():
    sc = scenarios.load("sine_with_dwell")
    too_much = dataclasses.replace(sc, lateral=dataclasses.replace(sc.lateral, amplitude=70.0))
    sim = Simulation(too_much, "mb")
    with pytest.raises(ModelRangeError, match="car spun or stopped"):
        sim.advance_to(sim.duration_ns)
