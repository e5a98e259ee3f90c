"""Driver programs and actuators."""

from __future__ import annotations

import math

import pytest

from vecu.plant import scenarios
from vecu.plant.actuators import Actuators, load_plant_params
from vecu.plant.driver import interp, sine_with_dwell
from vecu.plant.models.base import Command


def test_interp_is_piecewise_linear_and_held_outside():
    pts = ((1.0, 0.0), (3.0, 2.0))
    times = [p[0] for p in pts]
    assert interp(pts, times, 0.0) == 0.0
    assert interp(pts, times, 2.0) == pytest.approx(1.0)
    assert interp(pts, times, 9.0) == 2.0


def test_sine_with_dwell_shape():
    lat = scenarios.load("sine_with_dwell").lateral
    a = math.radians(lat.amplitude)
    f, t0 = lat.frequency, lat.start
    assert sine_with_dwell(lat, t0) == 0.0
    assert sine_with_dwell(lat, t0 + 0.25 / f) == pytest.approx(a)  # first peak, left
    assert sine_with_dwell(lat, t0 + 0.75 / f) == pytest.approx(-a)  # second peak
    assert sine_with_dwell(lat, t0 + 0.75 / f + 0.9 * lat.dwell) == -a  # dwell
    end = t0 + 1.0 / f + lat.dwell
    assert abs(sine_with_dwell(lat, end - 1e-6)) < 1e-4 and sine_with_dwell(lat, end + 1.0) == 0.0


@pytest.fixture
def act():
    return Actuators(load_plant_params(2), 1e-3), Command()


def test_brake_lag_balance_and_split(act):
    a, cmd = act
    p = a.params
    n = round(p.brake_tau / 1e-3)
    for _ in range(n):
        a.update(0.0, 0.0, 400.0, 50.0, cmd)
    total = cmd.brake.sum()
    assert total == pytest.approx((1 - math.exp(-1)) * 400.0 * p.brake_gain, rel=1e-3)
    assert cmd.brake[0] == cmd.brake[1] and cmd.brake[2] == cmd.brake[3]
    assert (cmd.brake[0] + cmd.brake[1]) / total == pytest.approx(p.brake_balance_front)


def test_drive_goes_to_the_driven_axle_within_limits(act):
    a, cmd = act
    p = a.params
    for _ in range(3000):
        a.update(0.0, 1e6, 0.0, 10.0, cmd)  # huge demand, low wheel speed: torque limit
    assert cmd.drive.sum() == pytest.approx(p.max_drive_torque, rel=1e-6)
    assert p.drive_share_front == 0.0 and cmd.drive[0] == 0.0 and cmd.drive[2] == cmd.drive[3]
    for _ in range(3000):
        a.update(0.0, 1e6, 0.0, 100.0, cmd)  # fast wheels: power limit
    assert cmd.drive.sum() * 100.0 == pytest.approx(p.max_drive_power, rel=1e-6)


def test_steering_ratio_and_rate_limit(act):
    a, cmd = act
    p = a.params
    a.update(1.0, 0.0, 0.0, 50.0, cmd)  # 1 rad demand: one step of the rate limit only
    assert cmd.swa == pytest.approx(p.max_steer_rate * p.steering_ratio * 1e-3)
    for _ in range(2000):
        a.update(1.0, 0.0, 0.0, 50.0, cmd)
    assert cmd.swa == 1.0 and cmd.delta[0] == cmd.delta[1] == pytest.approx(1.0 / p.steering_ratio)
    assert cmd.delta[2] == cmd.delta[3] == 0.0
