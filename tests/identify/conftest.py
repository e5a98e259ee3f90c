"""Synthetic runs with known coefficients: every identification fit must give them back.

``make_runs(seed)`` builds three runs (``tools.identify.table.RunTable``, 40 s in all) whose
truth follows the estimator's own models exactly with the coefficients of ``KNOWN``:
    ax, ay    smooth random accelerations (low-passed noise, +-6 m/s^2), steps included
    roll      k_r F(ay; w_r, zeta_r); pitch -k_p F(ax; w_p, zeta_p)
    Fz        the load model with ``KNOWN["loads"]`` and ``HEAVE`` on those accelerations
    slips     random kappa, alpha (kappa = 0 on free-rolling blocks); the wheel speeds and
              road-wheel angles that give them on the cr_vehicle2 geometry
    Fx, Fy    the tire model with ``KNOWN["tire"]`` at those slips, loads and roll
    T         front = b total while braking, d total under drive, split evenly per axle
    measured  ABS = w - age ax_m / R (+ noise), ax_m = ax - g sin(pitch) + b_x,
              ay_m = ay + g sin(roll) + b_y  (imu_gravity) or without the gravity
The suspension filters, body tilt, loads and tire forces come from the ECU's own kernels
(``ecu.observer.ekf_model``: ``suspension_step``, ``body_tilt``, ``wheel_load_dynamic``,
``tire_forces``) with the known coefficients in a parameter array, not from the code under
test: a fit that reads the model differently from the ECU cannot pass.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import load_params
from vecu.ecu.observer.ekf_model import (
    body_tilt,
    camber_heave,
    suspension_step,
    tire_forces,
    wheel_load_dynamic,
)
from vecu.ecu.observer.ekf_params import (
    CAMBER_HEAVE_KEYS,
    P_K_GRAV,
    P_K_LOADS,
    P_K_SUSP,
    P_K_TIRE,
    P_KT_CAMBER_HEAVE,
    TIRE_KEYS,
)
from vecu.ecu.observer.ekf_slots import A_AXF, A_AYF, A_FZ, A_HF
from vecu.ecu.observer.slots import N_AUX
from vecu.plant import truth as T
from vecu.tools.identify.suspension import FilterFit, SuspensionFit
from vecu.tools.identify.table import M_AX, M_AY, M_SWA, M_WS, M_YAW_RATE, N_MEAS, RunTable
from vecu.tools.identify.tire_ekf import wheel_positions

BASE = load_params("cr_vehicle2")
ROLL = FilterFit(frequency=13.0, damping=0.42, gradient=0.015, rms=0.0, at_edge=False)
PITCH = FilterFit(frequency=8.5, damping=0.33, gradient=0.006, rms=0.0, at_edge=False)
SUSP = SuspensionFit(roll=ROLL, pitch=PITCH)
HEAVE = (12.0, 0.25)  # (w_h [rad/s], zeta_h): a node of tools.identify.loads' grid
LOADS = np.array(
    [
        [2930.0, 20.0, -145.0, -60.0, -230.0, -85.0, -180.0, -4.0, -0.5, 6.0, -9.0],
        [2925.0, 17.0, -140.0, 50.0, 240.0, -80.0, 190.0, 3.0, 0.4, 5.0, -8.0],
        [2435.0, 3.0, 125.0, -12.0, -200.0, 75.0, -185.0, -2.0, 0.9, -4.0, 6.0],
        [2440.0, 2.0, 120.0, 15.0, 195.0, 70.0, 170.0, 2.5, -1.1, -3.5, 5.0],
    ]
)
TIRE = {
    "peak_x": 1.25,
    "shape_x": 1.4,
    "stiffness_x": 23.0,
    "curvature_x": 0.5,
    "peak_y": 1.05,
    "shape_y": 1.3,
    "stiffness_y": 19.0,
    "curvature_y": 0.2,
    "comb_bx": 15.0,
    "comb_cx": 0.9,
    "comb_by": 12.0,
    "comb_cy": 0.8,
    "load_peak_x": 0.15,
    "load_peak_y": -0.05,
    "load_stiffness_y": 0.05,
    "camber_roll": 1.5,
    "nominal_load": 2680.0,
    "camber_heave_front": 0.2,
    "camber_heave_rear": 0.08,
}
BRAKE_FRONT, DRIVE_FRONT = 0.66, 0.2
ROLL_ARM = 0.0035  # [m] f_rr R
ABS_AGE = 0.005  # [s]
G = 9.81
KNOWN = {
    "susp": SUSP, "heave": HEAVE, "loads": LOADS, "tire": TIRE, "brake": BRAKE_FRONT,
    "drive": DRIVE_FRONT,
}  # fmt: skip


def _known_params() -> np.ndarray:
    """cr_vehicle2's parameter array with the known estimator coefficients."""
    p = BASE.to_array()
    p[P_K_SUSP : P_K_SUSP + 8] = [
        ROLL.frequency, ROLL.damping, ROLL.gradient, PITCH.frequency, PITCH.damping,
        PITCH.gradient, *HEAVE,
    ]  # fmt: skip
    p[P_K_LOADS : P_K_LOADS + LOADS.size] = LOADS.ravel()
    p[P_K_TIRE : P_K_TIRE + len(TIRE_KEYS)] = [TIRE[k] for k, *_ in TIRE_KEYS]
    p[P_KT_CAMBER_HEAVE : P_KT_CAMBER_HEAVE + 2] = [TIRE[k] for k, *_ in CAMBER_HEAVE_KEYS]
    p[P_K_GRAV] = 1.0
    return p


P_KNOWN = _known_params()


def _kernel_model(ax: np.ndarray, ay: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, nose-down pitch, Fz (n, 4)) from the ECU's kernels, the filters at rest at the
    first sample and read after each cycle's steps (as the ECU publishes its loads); the
    model's load of cycle k is the truth of cycle k + 1 (the ECU's estimate instant,
    ``tools.identify.loads.LEAD``)."""
    aux = np.zeros(40)
    aux[A_AYF], aux[A_AXF], aux[A_HF] = ay[0], ax[0], ay[0] ** 2
    roll, pitch, fz = np.zeros(ax.size), np.zeros(ax.size), np.zeros((ax.size, 4))
    for k in range(ax.size):
        suspension_step(aux, ax[k], ay[k], P_KNOWN, 0.001, 10)
        roll[k], pitch[k] = body_tilt(aux, P_KNOWN)
        for w in range(4):
            if k + 1 < ax.size:
                fz[k + 1, w] = wheel_load_dynamic(P_KNOWN, aux, w, ax[k], ay[k])
    fz[0] = fz[1]
    return roll, pitch, fz


def _kernel_tire(kappa, alpha, fz, roll) -> tuple[np.ndarray, np.ndarray]:
    """The ECU's tire kernels on (n, 4) rows: the shape (``tire_forces``) and each axle's
    camber thrust of its travel (``camber_heave``, the loads over LOADS' c0)."""
    out = np.array(
        [tire_forces(P_KNOWN, *a) for a in zip(kappa.ravel(), alpha.ravel(), fz.ravel(),
                                                 roll.ravel(), strict=True)]
    )  # fmt: skip
    aux = np.zeros(N_AUX)
    cam = np.zeros(fz.shape)
    for k in range(fz.shape[0]):
        aux[A_FZ : A_FZ + 4] = fz[k]
        cam[k] = [camber_heave(P_KNOWN, aux, w) for w in range(4)]
    return out[:, 0].reshape(kappa.shape), out[:, 1].reshape(kappa.shape) + cam


def _smooth(rng: np.random.Generator, n: int, scale: float, tau: float) -> np.ndarray:
    """Low-passed noise with a few steps, std about ``scale``."""
    x = np.zeros(n)
    a = 0.01 / tau
    e = rng.normal(0.0, 1.0, n)
    for k in range(1, n):
        x[k] = x[k - 1] + a * (e[k] * 3.0 - x[k - 1])
    steps = np.repeat(rng.choice([-1.0, 0.0, 1.0], n // 150 + 1), 150)[:n]
    x = x / (np.std(x) + 1e-12) + steps
    return scale * x / (np.std(x) + 1e-12)


def make_run(seed: int, n: int = 1300, gravity: bool = True, name: str = "") -> RunTable:
    rng = np.random.default_rng(seed)
    tr = np.zeros((n, T.N_TRUTH))
    ax = np.clip(_smooth(rng, n, 2.5, 0.3), -6, 6)
    ay = np.clip(_smooth(rng, n, 3.0, 0.4), -6, 6)
    tr[:, T.AX], tr[:, T.AY] = ax, ay
    tr[:, T.ROLL], tr[:, T.PITCH], fz = _kernel_model(ax, ay)
    tr[:, T.FZ : T.FZ + 4] = fz
    vx = 18.0 + 3.0 * np.sin(np.arange(n) * 0.002 + seed)
    tr[:, T.VX], tr[:, T.VY] = vx, rng.normal(0.0, 0.2, n)
    tr[:, T.YAW_RATE] = ay / vx
    delta = np.clip(_smooth(rng, n, 0.03, 0.3), -0.1, 0.1)
    tr[:, T.DELTA] = tr[:, T.DELTA + 1] = delta
    kappa = np.clip(rng.normal(0.0, 0.05, (n, 4)), -0.2, 0.2)
    kappa = np.where(kappa < 0.0, -1.0, 1.0) * np.maximum(np.abs(kappa), 0.01)  # not free
    free = (np.arange(n) // 100) % 5 == 0  # free-rolling blocks: 20 % of the rows
    kappa[free] = 0.0
    xy = wheel_positions(BASE)
    vxb = vx[:, None] - tr[:, T.YAW_RATE, None] * xy[:, 1]
    vyb = tr[:, T.VY, None] + tr[:, T.YAW_RATE, None] * xy[:, 0]
    d = tr[:, T.DELTA : T.DELTA + 4]
    v_lon = vxb * np.cos(d) + vyb * np.sin(d)
    v_lat = -vxb * np.sin(d) + vyb * np.cos(d)
    radius = np.asarray(BASE.rolling_radius)
    omega = (kappa * np.maximum(np.abs(v_lon), BASE.slip_speed_min) + v_lon) / radius
    tr[:, T.OMEGA : T.OMEGA + 4] = omega
    alpha = np.arctan(-v_lat / np.maximum(np.abs(v_lon), BASE.slip_speed_min))
    roll = np.repeat(tr[:, T.ROLL, None], 4, axis=1)
    fx, fy = _kernel_tire(kappa, alpha, fz, roll)
    tr[:, T.FX : T.FX + 4], tr[:, T.FY : T.FY + 4] = fx, fy
    total = 1500.0 * np.clip(_smooth(rng, n, 1.0, 0.3), -2.0, 1.0)
    share = np.where(total < 0.0, BRAKE_FRONT, DRIVE_FRONT)
    front, rear = share * total, (1.0 - share) * total
    # [N m] rolling resistance per wheel: -10 and, apart inside an axle, -ROLL_ARM Fz
    rr = -10.0 - ROLL_ARM * (fz - np.repeat(0.5 * (fz[:, 0::2] + fz[:, 1::2]), 2, axis=1))
    tr[:, T.TORQUE : T.TORQUE + 4] = np.column_stack([front, front, rear, rear]) / 2 + rr
    meas = np.full((n, N_MEAS), np.nan)
    g_on = 1.0 if gravity else 0.0
    meas[:, M_AX] = ax - g_on * G * np.sin(tr[:, T.PITCH]) + 0.05 + rng.normal(0, 0.02, n)
    meas[:, M_AY] = ay + g_on * G * np.sin(tr[:, T.ROLL]) - 0.03 + rng.normal(0, 0.02, n)
    meas[:, M_WS : M_WS + 4] = (
        omega - ABS_AGE * meas[:, M_AX, None] / radius + rng.normal(0.0, 0.02, (n, 4))
    )
    meas[:, M_YAW_RATE] = tr[:, T.YAW_RATE]
    meas[:, M_SWA] = delta * BASE.steering_ratio
    t = np.arange(n) * 0.01
    return RunTable(name or f"synthetic{seed}", t, meas, tr, "synthetic")


def make_runs(seed: int = 1, gravity: bool = True) -> list[RunTable]:
    return [make_run(seed + k, gravity=gravity) for k in range(3)]


@pytest.fixture(scope="session")
def runs() -> list[RunTable]:
    return make_runs()


@pytest.fixture(scope="session")
def logs(tmp_path_factory):
    """A 9 s calibration-drive log with truth, and a 1 s one without."""
    from vecu.tools.cli import main

    d = tmp_path_factory.mktemp("logs")
    common = ["run", "--no-report", "--no-progress", "--scenario", "calibration_drive"]
    assert main([*common, "--duration", "9", "--out", str(d / "truth")]) == 0
    assert main([*common, "--duration", "1", "--no-truth", "--out", str(d / "none")]) == 0
    return {"truth": d / "truth" / "traffic.log", "none": d / "none" / "traffic.log"}
