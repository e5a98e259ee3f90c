"""Physical consistency of the recorded truth on both models (ISO 8855, SI).

Identities checked on every plant step (dt = 1 ms):
    ax = dVx/dt - r Vy,  ay = dVy/dt + r Vx      (central differences, O(dt^2))
    Iw dw/dt = -R Fx + T                          (backward difference against the mean of Fx
                                                   over the step; T is held over the step)
    sum Fz = m g                                  (exact for the two-track model's eq. 16;
                                                   the multi-body model has vertical dynamics)
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.plant import scenarios
from vecu.plant.truth import NAMES, WHEELS

G = 9.81
ALL = scenarios.names()
MB_FULL = "paper_braking_in_turn"  # the one full multi-body run outside the slow set
ACC_TOL = 0.02  # [m/s^2] kinematic-acceleration identity (measured worst: 0.007)
WHEEL_TOL = 0.5  # [N m] wheel identity (measured worst: 0.19 N m, torque steps included)


def _cases():
    for name in ALL:
        yield pytest.param(name, "twotrack", id=f"{name}-twotrack")
        marks = () if name == MB_FULL else (pytest.mark.slow,)
        yield pytest.param(name, "mb", id=f"{name}-mb", marks=marks)


@pytest.mark.parametrize(("name", "model"), list(_cases()))
def test_scenario_runs_to_its_end_consistently(record, name, model):
    rec, sim = record(name, model)
    m = sim.model
    dt = sim.dt
    assert sim.finished and rec["t"][-1] == pytest.approx(sim.scenario.duration)
    assert set(rec) == {*NAMES, "t"}
    assert all(np.isfinite(v).all() for v in rec.values())
    assert rec["vx"][-1] > 3.0

    vx, vy, r = rec["vx"], rec["vy"], rec["yaw_rate"]
    ax_fd = (vx[2:] - vx[:-2]) / (2 * dt) - r[1:-1] * vy[1:-1]
    ay_fd = (vy[2:] - vy[:-2]) / (2 * dt) + r[1:-1] * vx[1:-1]
    assert np.abs(ax_fd - rec["ax"][1:-1]).max() < ACC_TOL
    assert np.abs(ay_fd - rec["ay"][1:-1]).max() < ACC_TOL

    for w in WHEELS:
        om, fx, tq = rec[f"omega_{w}"], rec[f"fx_{w}"], rec[f"torque_{w}"]
        lhs = m.wheel_inertia * np.diff(om) / dt
        rhs = -m.radius * 0.5 * (fx[1:] + fx[:-1]) + tq[1:]
        assert np.abs(lhs - rhs).max() < WHEEL_TOL, w

    fz = sum(rec[f"fz_{w}"] for w in WHEELS) / (m.mass * G)
    if model == "twotrack":
        assert np.abs(fz - 1.0).max() < 1e-9
    else:  # heave/pitch/roll transients of the suspension
        assert np.abs(fz - 1.0).max() < 0.06 and abs(fz.mean() - 1.0) < 0.003


@pytest.mark.parametrize("model", ["twotrack", "mb"])
def test_paper_turn_radius_before_braking(record, model):
    rec, _ = record("paper_braking_in_turn", model)
    t = rec["t"]
    sel = (t >= 3.5) & (t < 4.0)
    radius = rec["vx"][sel] / rec["yaw_rate"][sel]
    assert np.abs(radius - 100.0).max() < 3.0
    assert rec["vx"][sel].mean() * 3.6 == pytest.approx(70.0, abs=0.5)
    # Braking from t = 4 s: decelerating, brake torques on every wheel.
    brk = (t > 4.5) & (t < 9.0)
    assert (rec["ax"][brk] < -1.5).all()
    assert all((rec[f"torque_{w}"][brk] < -100.0).all() for w in WHEELS)


@pytest.mark.parametrize("model", ["twotrack", "mb"])
def test_steer_left_gives_positive_yaw_rate_and_ay(record, model):
    rec, _ = record("step_steer", model)
    sel = rec["t"] > 2.0
    assert (rec["swa"][sel] > 0).all() and (rec["delta_FL"][sel] > 0).all()
    assert (rec["yaw_rate"][sel] > 0.1).all() and (rec["ay"][sel] > 2.0).all()
    assert rec["pos_y"][-1] > 5.0 and rec["yaw"][-1] > 0.3  # turned left (ISO: y left)
    assert (rec["fy_FL"][sel] > 0).all() and (rec["fy_RR"][sel] > 0).all()  # forces to the left
    # Outer (right) wheels carry more load in a left turn.
    assert (rec["fz_FR"][sel] > rec["fz_FL"][sel]).all()
    if model == "mb":  # body rolls right side down (ISO roll > 0)
        assert (rec["roll"][sel] > 0).all()


def test_mb_pitches_nose_down_when_braking(record):
    rec, _ = record("paper_braking_in_turn", "mb")
    sel = (rec["t"] > 4.5) & (rec["t"] < 9.0)
    assert (rec["pitch"][sel] > 0).all()  # ISO: positive pitch is nose down


def test_models_agree_on_the_paper_manoeuvre(record):
    """Same vehicle, same driver: the BO model tracks the multi-body plant closely."""
    mb, _ = record("paper_braking_in_turn", "mb")
    tt, _ = record("paper_braking_in_turn", "twotrack")
    assert np.abs(mb["vx"] - tt["vx"]).max() < 0.2
    assert np.abs(mb["yaw_rate"] - tt["yaw_rate"]).max() < 0.02
