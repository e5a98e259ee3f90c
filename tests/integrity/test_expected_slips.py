"""The slip each wheel should show (``ecu.runtime.slips``): the vehicle file's tire curve,
inverted, not its small-slip line.

Oracle: the ekf's own forward tire model (``ekf_model.tire_forces``, pure longitudinal slip)
for the shipped CommonRoad vehicle files; and a whole fault-free run on the multi-body plant
where a driven wheel works hard (accelerating in a turn, vehicle 1, front drive): with the
linear law its left/right residual reached 104 % of the limit and the wheel was named
WS_FAULT_FL.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer.ekf_model import tire_forces
from vecu.ecu.observer.params import load_params
from vecu.ecu.runtime import slots as rs
from vecu.ecu.runtime.slips import slip_of_force, slip_stiffness
from vecu.tools.rig.embedded import EmbeddedRun


def _peak(p: np.ndarray, fz: float, sign: float) -> float:
    return max(abs(tire_forces(p, sign * q, 0.0, fz, 0.0)[0]) for q in np.linspace(0.0, 0.5, 501))


@pytest.mark.parametrize("vehicle", [1, 2, 3])
def test_the_slip_is_where_the_tire_curve_gives_the_force(vehicle):
    p = load_params(f"cr_vehicle{vehicle}").to_array()
    checked = 0
    for fz in (1500.0, 3500.0, 6000.0):
        for s in np.linspace(-0.1, 0.1, 41):
            fx, _ = tire_forces(p, s, 0.0, fz, 0.0)
            if abs(fx) > 0.9 * _peak(p, fz, 1.0 if s >= 0 else -1.0):
                continue  # near the peak the curve is flat: the slip is taken at USE_MAX
            assert slip_of_force(p, fx, fz) == pytest.approx(s, abs=1e-9)
            checked += 1
    assert checked > 60


def test_small_forces_give_the_linear_slip(vehicle=2):
    p = load_params(f"cr_vehicle{vehicle}").to_array()
    fz = 4000.0
    for fx in (-50.0, 20.0, 80.0):
        linear = fx / (slip_stiffness(p, 0) * fz)
        assert slip_of_force(p, fx, fz) == pytest.approx(linear, rel=2e-3)


def test_a_hard_working_driven_wheel_is_not_named_faulty():
    run = EmbeddedRun("accel_in_turn", vehicle=1, truth=False, bus="lockstep")
    res = run.run()
    named = [int(run.ecu.c[rs.C_INCONSISTENT_CYCLES + k]) for k in range(4)]
    assert named == [0, 0, 0, 0], named
    assert res.sensor_fault.sum() == 0


def test_wheels_braked_at_their_friction_peak_are_not_named_faulty():
    # hard_braking_stop, vehicle 1: at 0.9 g the rear wheels' share of M ax is past 95 % of
    # their tire's peak (ABS), where the slip is not set by the force: the left/right check
    # holds (it named RR for 0.95 s of this fault-free stop)
    run = EmbeddedRun("hard_braking_stop", vehicle=1, truth=False, bus="lockstep")
    run.run()
    named = [int(run.ecu.c[rs.C_INCONSISTENT_CYCLES + k]) for k in range(4)]
    assert named == [0, 0, 0, 0], named
