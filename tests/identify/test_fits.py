"""Each fit module gives back the coefficients a synthetic run was made with (conftest).

Pass criteria (the data follow the models exactly, so the tolerances are small):
  * the cycle filter equals the ECU's kernel ``suspension_step`` to 1e-9 on a random input;
  * suspension: frequency within 0.1 rad/s, damping within 0.01, gradient within 0.5 %;
  * loads: the heave filter's grid node and the 11 x 4 coefficients within 1e-6 (relative to
    the largest of each wheel);
  * static report: the mass, CG position and height, transfer height and roll share that
    a physical load model was built from;
  * tire: forces within 1 N RMS and the peaks and stiffnesses within 1 %;
  * split: brake balance, drive split and rolling-resistance arm within 1e-6 (and within 0.01
    from one steady brake level, where slope and intercept cannot be told apart); no rolling
    resistance from runs without load differences; radius within 1e-6 m;
  * sensors: ABS age within 0.3 ms, the gravity gain near 1 with gravity, near 0 without.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.identify.conftest import (
    ABS_AGE,
    BASE,
    HEAVE,
    LOADS,
    PITCH,
    ROLL,
    ROLL_ARM,
    SUSP,
    TIRE,
    make_runs,
)
from vecu.ecu.observer import load_params
from vecu.ecu.observer.ekf_model import camber_heave, suspension_step, tire_forces
from vecu.ecu.observer.ekf_params import P_K_LOADS, P_K_SUSP, P_K_TIRE, P_KT_CAMBER_HEAVE
from vecu.ecu.observer.ekf_slots import A_AXF, A_AXF_D, A_AYF, A_AYF_D, A_FZ, A_HF, A_HF_D
from vecu.ecu.observer.slots import N_AUX
from vecu.plant import truth as T
from vecu.tools.identify.filters import second_order
from vecu.tools.identify.loads import LoadFit, fit_loads
from vecu.tools.identify.radius import fit_radius
from vecu.tools.identify.sensors import fit_sensors
from vecu.tools.identify.split import fit_split
from vecu.tools.identify.static import static_report
from vecu.tools.identify.suspension import fit_suspension
from vecu.tools.identify.tire_ekf import KEYS, camber_forces, fit_tire, force_errors, mf, samples


def test_cycle_filter_is_the_ecu_kernel():
    p = load_params("cr_vehicle2").to_array()
    p[P_K_SUSP : P_K_SUSP + 8] = [13.5, 0.45, 0.01, 9.0, 0.3, 0.005, 11.0, 0.2]
    rng = np.random.default_rng(3)
    ay, ax = np.cumsum(rng.normal(0, 0.3, (2, 400)), axis=1)
    aux = np.zeros(40)
    aux[A_AYF], aux[A_AXF] = ay[0], ax[0]  # at rest at the first input, as the fit starts
    aux[A_HF] = ay[0] ** 2
    got = []
    for k in range(ay.size):
        suspension_step(aux, ax[k], ay[k], p, 0.001, 10)
        got.append((aux[A_AYF], aux[A_AYF_D], aux[A_AXF], aux[A_AXF_D], aux[A_HF], aux[A_HF_D]))
    got = np.array(got)
    heave = second_order(ay**2, 11.0, 0.2)
    want = np.column_stack([*second_order(ay, 13.5, 0.45), *second_order(ax, 9.0, 0.3), *heave])
    assert np.max(np.abs(got - want)) < 1e-9 * max(1.0, np.max(np.abs(got)))


def test_suspension_filters_are_recovered(runs):
    fit = fit_suspension(runs)
    for got, want in ((fit.roll, ROLL), (fit.pitch, PITCH)):
        assert abs(got.frequency - want.frequency) <= 0.1
        assert abs(got.damping - want.damping) <= 0.01
        assert abs(got.gradient / want.gradient - 1.0) <= 0.005
        assert got.rms < 1e-4 and not got.at_edge


def test_load_model_is_recovered(runs):
    fit = fit_loads(runs, SUSP)
    assert fit.heave == HEAVE and not fit.heave_at_edge  # the heave filter's grid node
    err = np.abs(fit.coef - LOADS).max(axis=1) / np.abs(LOADS).max(axis=1)
    assert err.max() < 1e-6, err
    assert fit.rms.max() < 1e-6


def test_static_report_gives_the_geometry_back(runs):
    b = BASE
    m, h, h_roll, share, lf = 1100.0, 0.55, 0.65, 0.6, 1.2
    wb = b.wheelbase
    g = b.gravity
    coef = np.zeros((4, 9))
    front, rear = m * g * (wb - lf) / wb, m * g * lf / wb
    coef[:, 0] = [front / 2, front / 2, rear / 2, rear / 2]
    coef[:, 1] = [-m * h / wb / 2] * 2 + [m * h / wb / 2] * 2  # c1 (c2 = 0): steady state
    lat_f = share * m * h_roll / (2 * b.half_track_front)  # per wheel, per m/s^2
    lat_r = (1 - share) * m * h_roll / (2 * b.half_track_rear)
    coef[:, 4] = [-lat_f, lat_f, -lat_r, lat_r]
    rep = static_report(LoadFit(coef, np.zeros(4), 0), b, runs, SUSP)
    assert rep.mass == pytest.approx(m)
    assert rep.lf == pytest.approx(lf)
    assert rep.cg_height == pytest.approx(h)
    assert rep.load_height == pytest.approx(h_roll)
    assert rep.roll_share_front == pytest.approx(share)
    assert rep.front_axle == pytest.approx(front)


def test_tire_model_is_the_ecu_kernel():
    p = load_params("cr_vehicle2").to_array()
    p[P_K_TIRE : P_K_TIRE + len(KEYS)] = [TIRE[k] for k in KEYS]
    rng = np.random.default_rng(5)
    kap, al = rng.uniform(-0.4, 0.4, (2, 300))
    fz, roll = rng.uniform(-500, 9000, 300), rng.uniform(-0.1, 0.1, 300)
    fx, fy = mf(TIRE, kap, al, fz, roll)
    want = np.array([tire_forces(p, *a) for a in zip(kap, al, fz, roll, strict=True)])
    assert np.max(np.abs(np.column_stack([fx, fy]) - want)) < 1e-8


def test_tire_model_is_recovered(runs):
    fit = fit_tire(runs, BASE, TIRE["nominal_load"], LOADS[:, 0])
    err = force_errors(samples(runs, BASE, LOADS[:, 0]), fit.coef)
    assert err["fx_rms"] < 1.0 and err["fy_rms"] < 1.0, err
    keys = ("peak_x", "stiffness_x", "peak_y", "stiffness_y", "camber_roll")
    for k in (*keys, "camber_heave_front", "camber_heave_rear"):
        assert fit.coef[k] == pytest.approx(TIRE[k], rel=0.01), k
    assert fit.coef["nominal_load"] == TIRE["nominal_load"]


def test_camber_of_the_travel_is_the_ecu_kernel():
    """identify's camber_forces is the ECU's camber_heave: the axle's mean load change over
    its static loads, the left wheel's sign, the right one opposite, per axle's coefficient."""
    p = load_params("cr_vehicle2").to_array()
    p[P_K_LOADS : P_K_LOADS + LOADS.size] = LOADS.ravel()
    p[P_KT_CAMBER_HEAVE : P_KT_CAMBER_HEAVE + 2] = [0.2, -0.07]
    coef = {"camber_heave_front": 0.2, "camber_heave_rear": -0.07}
    rng = np.random.default_rng(3)
    fz = LOADS[:, 0] + rng.uniform(-1500.0, 1500.0, (50, 4))
    static = LOADS[:, 0]
    heave = np.repeat(0.5 * (fz[:, 0::2] + fz[:, 1::2] - static[0::2] - static[1::2]), 2, 1)
    wheel = np.broadcast_to(np.arange(4), fz.shape)
    want = camber_forces(coef, wheel, heave)
    aux = np.zeros(N_AUX)
    for k in range(fz.shape[0]):
        aux[A_FZ : A_FZ + 4] = fz[k]
        got = [camber_heave(p, aux, w) for w in range(4)]
        assert np.allclose(got, want[k], atol=1e-9)
    assert np.allclose(want[:, 0], -want[:, 1]) and np.allclose(want[:, 2], -want[:, 3])


def test_brake_balance_and_drive_split_are_recovered(runs):
    fit = fit_split(runs)
    assert fit.brake.share == pytest.approx(0.66, abs=1e-6)
    assert fit.drive.share == pytest.approx(0.2, abs=1e-6)
    # rolling resistance -10 N m per wheel: front = b (total + 40) - 20
    assert fit.brake.offset == pytest.approx(40.0 * 0.66 - 20.0, abs=1e-4)


def test_rolling_resistance_arm_is_recovered(runs):
    fit = fit_split(runs).rolling
    assert fit.arm == pytest.approx(ROLL_ARM, rel=1e-6)
    assert fit.rows > 100 and fit.rms < 1e-6


def test_no_load_difference_gives_no_rolling_resistance(runs):
    from vecu.tools.identify.split import fit_rolling

    level = []
    for tb in runs:
        tr = tb.truth.copy()
        tr[:, T.FZ : T.FZ + 4] = 3000.0  # straight and level: the axles' loads equal
        level.append(dataclasses.replace(tb, truth=tr))
    fit = fit_rolling(level)
    assert fit.arm == 0.0 and fit.rows == 0


def test_one_steady_brake_level_still_gives_the_balance():
    from vecu.tools.identify.split import fit_share

    rng = np.random.default_rng(2)
    total = np.full(300, -916.0) + rng.normal(0.0, 1.0, 300)
    # rolling resistance -20 N m front, -36 in all, and what moves one axle alone (loads,
    # the truth's 2 N m quantization): as the paper's braking in turn (slope and intercept
    # gave 0.513 there)
    front = 0.66 * (total + 36.0) - 20.0 + rng.normal(0.0, 2.0, 300)
    fit = fit_share(front, total, "braking")
    assert fit.through_origin
    assert fit.share == pytest.approx(0.66, abs=0.005)


def test_rolling_radius_is_recovered(runs):
    fit = fit_radius(runs, BASE)
    assert np.allclose(fit.radius, BASE.rolling_radius, atol=1e-6)
    assert min(fit.rows) > 100


@pytest.mark.parametrize("gravity", [True, False])
def test_abs_age_and_imu_gravity_are_recovered(gravity):
    fit = fit_sensors(make_runs(7, gravity=gravity), BASE)
    assert fit.abs_age == pytest.approx(ABS_AGE, abs=3e-4)
    assert fit.gravity_gain == pytest.approx(1.0 if gravity else 0.0, abs=0.05)
    assert fit.imu_gravity is gravity


def test_scored_rows_skip_the_warm_up_and_incomplete_truth(runs):
    from vecu.tools.identify.loads import scored_rows

    tb = runs[0]
    tr = tb.truth.copy()
    tr[100, T.FX] = np.nan
    ok = scored_rows(type(tb)(tb.name, tb.t, tb.meas, tr))
    assert not ok[:50].any() and not ok[100] and ok[50:100].all()
