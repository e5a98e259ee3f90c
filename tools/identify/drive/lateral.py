"""Cornering stiffness per load from the yaw response: an output-error fit of a two-track model.

Why not the steady-state understeer gradient: the ekf's tire model has one cornering
stiffness per unit load for every wheel (``stiffness_y``, K_y [1/rad]); a linear single-track
car whose axles' stiffness is proportional to their loads is neutral (understeer gradient
(m_f / C_f - m_r / C_r) = 0), so the gradient tells nothing about K_y. The transient does:
the yaw rate's rise time and damping after a steering input scale with K_y.

Model (states Vy [m/s], r [rad/s]; inputs V(t) the wheels' speed, delta(t) = swa / ratio
the front road-wheel angle [rad]; no roll, no longitudinal slip, Euler steps of ``H`` s):

    alpha_k = delta_k - atan2(Vy + r x_k, V - r y_k)     slip angle of wheel k [rad]
    Fy_k    = Fz_k D sin(C atan(B a - E (B a - atan(B a))))   (``priors.TIRE_PRIOR`` shape,
              B = K_y (1 + load_stiffness_y dfz) / (C D), D = peak_y (1 + load_peak_y dfz))
    M dVy   = sum_k Fy_k cos(delta_k) - M r V
    Izz dr  = sum_k x_k Fy_k cos(delta_k)

Fz_k the prior load model at steady state (static loads plus the lateral transfer on r V),
(x_k, y_k) the wheel positions from the sheet, M and Izz the sheet's (``priors.yaw_inertia``).
The model restarts (Vy = 0, r = r_m) where the car is below ``kinematics.V_MIN``.
Method: bounded scalar minimisation of the RMS difference between the model's r and the gyro
(minus its offset) over the moving rows (``K_RANGE``); the uncertainty is where that RMS
rises by ``SIGMA_RISE`` (a tenth of the fit's own residual). Needs cornering: the 95th
percentile of |r V| above ``MIN_AY``. The model's dVy/dt is what the roll fit adds to r V.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.kinematics import V_MIN, Prepared
from vecu.tools.identify.drive.sheet import Sheet
from vecu.tools.identify.drive.source import CYCLE_S

H = 0.002  # [s] Euler step
K_RANGE = (4.0, 60.0)  # [1/rad] search interval of K_y
MIN_AY = 3.0  # [m/s^2] cornering needed
SIGMA_RISE = 0.1  # [-] relative RMS rise that bounds the uncertainty


@dataclass(frozen=True)
class LateralFit:
    stiffness_y: float | None  # [1/rad] None: the drive lacks cornering
    sigma: float  # [1/rad]
    rms: float  # [rad/s] yaw-rate residual
    ay_p95: float  # [m/s^2] cornering the drive holds
    rows: int
    dvy: list[np.ndarray] | None  # [m/s^2] per drive: the model's dVy/dt


def _positions(sheet: Sheet) -> list[tuple[float, float]]:
    ef, er = sheet.track_front / 2.0, sheet.track_rear / 2.0
    return [(sheet.lf, ef), (sheet.lf, -ef), (-sheet.lr, er), (-sheet.lr, -er)]


def simulate(p: Prepared, sheet: Sheet, ky: float) -> tuple[np.ndarray, np.ndarray]:
    """(r, dVy/dt) of the model (module docstring) along one drive, per 10 ms row."""
    c = priors.tire_coefficients(sheet, {"stiffness_y": ky})
    loads = priors.load_coefficients(sheet)
    fzn = c["nominal_load"]
    pos = _positions(sheet)
    mass, izz = sheet.mass, priors.yaw_inertia(sheet)
    cy, ey, dy0, lpy, lsy = (
        c["shape_y"],
        c["curvature_y"],
        c["peak_y"],
        c["load_peak_y"],
        c["load_stiffness_y"],
    )
    n = p.speed.size
    r_out, dvy_out = np.zeros(n), np.zeros(n)
    vy, r = 0.0, 0.0
    steps = round(CYCLE_S / H)
    for i in range(n):
        v, d = float(p.speed[i]), float(p.delta[i])
        if not p.ok[i] or v < V_MIN:
            vy, r = 0.0, float(p.r[i]) if math.isfinite(p.r[i]) else 0.0
            r_out[i], dvy_out[i] = r, 0.0
            continue
        ay = r * v
        fz = [loads[k, 0] + loads[k, 4] * ay for k in range(4)]
        dvy = 0.0
        for _ in range(steps):
            fy_sum, mz = 0.0, 0.0
            for k, (x, y) in enumerate(pos):
                dk = d if k < 2 else 0.0
                alpha = dk - math.atan2(vy + r * x, max(v - r * y, 0.5))
                dfz = (fz[k] - fzn) / fzn
                dd = max(dy0 * (1.0 + lpy * dfz), 0.05)
                b = ky * (1.0 + lsy * dfz) / (cy * dd) * alpha
                fy = max(fz[k], 0.0) * dd * math.sin(cy * math.atan(b - ey * (b - math.atan(b))))
                fyc = fy * math.cos(dk)
                fy_sum += fyc
                mz += x * fyc
            dvy = fy_sum / mass - r * v
            vy += H * dvy
            r += H * mz / izz
        r_out[i], dvy_out[i] = r, dvy
    return r_out, dvy_out


def _cost(preps: Sequence[Prepared], sheet: Sheet, ky: float) -> float:
    se, n = 0.0, 0
    for p in preps:
        r, _ = simulate(p, sheet, ky)
        e = (r - p.r)[p.ok]
        se += float(e @ e)
        n += int(e.size)
    return math.sqrt(se / n) if n else float("nan")


def fit_lateral(preps: Sequence[Prepared], sheet: Sheet) -> LateralFit:
    """K_y from the yaw response (module docstring)."""
    from scipy.optimize import minimize_scalar

    ay = np.concatenate([np.abs(p.r * p.speed)[p.ok] for p in preps])
    rows = int(ay.size)
    p95 = float(np.percentile(ay, 95)) if rows else 0.0
    if rows < 200 or p95 < MIN_AY:
        return LateralFit(None, float("nan"), float("nan"), p95, rows, None)
    res = minimize_scalar(
        lambda k: _cost(preps, sheet, k), bounds=K_RANGE, method="bounded", options={"xatol": 0.1}
    )
    ky, best = float(res.x), float(res.fun)
    target = best * (1.0 + SIGMA_RISE)
    lo, hi = ky, ky
    for step in (0.05, 0.1, 0.2, 0.4):
        if _cost(preps, sheet, ky * (1.0 - step)) < target:
            lo = ky * (1.0 - step)
        if _cost(preps, sheet, ky * (1.0 + step)) < target:
            hi = ky * (1.0 + step)
    sigma = max((hi - lo) / 2.0, 0.05 * ky)
    dvy = [simulate(p, sheet, ky)[1] for p in preps]
    return LateralFit(ky, sigma, best, p95, rows, dvy)
