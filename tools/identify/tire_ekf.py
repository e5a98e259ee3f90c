"""Fit of the ekf mode's tire model: the 17 keys of [estimator.tire] and its 2 optional ones.

Model (``ecu.observer.ekf_model.tire_forces``, per unit of load, Magic-Formula shape):
    Fx0 = Fz Dx sin(Cx atan(Bx k - Ex (Bx k - atan(Bx k)))) cos(Ccx atan(Bcx alpha))
    Fy0 = Fz [Dy sin(Cy atan(By a - Ey (By a - atan(By a)))) cos(Ccy atan(Bcy kappa))
              + camber_roll roll]
D = peak (1 + load_peak dfz) (at least 0.05), Bx = Kx / (Cx Dx),
By = Ky (1 + load_stiffness_y dfz) / (Cy Dy), dfz = (Fz - Fz_nominal) / Fz_nominal,
with the slips of the wheel (``slips``, the ECU's ``tire_of_state``): kappa =
(w R_r - v_lon) / max(|v_lon|, v_min), alpha = atan(-v_lat / max(|v_lon|, v_min)) [-, rad],
v_lon, v_lat the contact point's speed in the wheel frame [m/s], Fz [N], roll the body roll
[rad]. ``mf`` is that model in vectorised numpy (a test checks it against the kernel).

Method (the prototype's ``tfit2.py``): scipy's bounded least squares (trust-region
reflective, ``x_scale="jac"``) of the truth Fx and Fy [kN] of every wheel, on the truth
slips, loads and roll of the training runs (every ``STRIDE``-th scored row), over the 16
shape coefficients and the 2 camber ones within ``BOUNDS``; nominal_load is fixed (the mean
static load). Geometry, rolling radii and v_min come from the base file: they are what the ECU
will use.
With them, the camber of the axles' travel (``camber_heave_front`` / ``_rear``, the ECU's
``camber_heave``; ``camber_forces``): Fy += s c (Fz_L + Fz_R - c0_L - c0_R) / 2 per axle,
s = +1 left, -1 right, c0 the static loads (the load model's, as the ECU takes them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.ecu.observer.ekf_params import CAMBER_HEAVE_KEYS, TIRE_KEYS
from vecu.plant import truth as T
from vecu.tools.cli.errors import UserError
from vecu.tools.identify import require_scipy
from vecu.tools.identify.loads import scored_rows
from vecu.tools.identify.table import RunTable

KEYS = tuple(k for k, *_ in TIRE_KEYS)  # the 17 keys, the kernel's order
CAMBER_HEAVE = tuple(k for k, *_ in CAMBER_HEAVE_KEYS)  # the optional keys, fitted too
FREE = KEYS[:16] + CAMBER_HEAVE  # all but nominal_load
# key: (low, start, high): the prototype's bounds, inside the schema's ranges (ekf_params)
BOUNDS: dict[str, tuple[float, float, float]] = {
    "peak_x": (0.5, 1.0, 2.0),
    "shape_x": (1.0, 1.5, 2.0),
    "stiffness_x": (5.0, 22.0, 60.0),
    "curvature_x": (-2.0, 0.0, 1.0),
    "peak_y": (0.5, 1.0, 2.0),
    "shape_y": (1.0, 1.4, 2.0),
    "stiffness_y": (5.0, 20.0, 60.0),
    "curvature_y": (-2.0, 0.0, 1.0),
    "comb_bx": (0.0, 10.0, 30.0),
    "comb_cx": (0.5, 1.0, 2.0),
    "comb_by": (0.0, 7.0, 30.0),
    "comb_cy": (0.5, 1.0, 2.0),
    "load_peak_x": (-0.5, 0.0, 0.5),
    "load_peak_y": (-0.5, 0.0, 0.5),
    "load_stiffness_y": (-0.5, 0.0, 0.5),
    "camber_roll": (-5.0, 1.5, 5.0),
    "camber_heave_front": (-1.0, 0.0, 1.0),
    "camber_heave_rear": (-1.0, 0.0, 1.0),
}
STRIDE = 2  # every other 10 ms row (neighbours are strongly correlated)
SCALE = 1000.0  # [N] residual unit
REL_FLOOR = 300.0  # [N] relative errors over samples above this |truth| (SPEC 5)
MAX_NFEV = 300


@dataclass(frozen=True)
class TireSamples:
    """Per-wheel samples stacked: slips, load, roll, the truth forces, the wheel's index and
    its axle's mean load change over the static loads (``camber_forces``; all (n,))."""

    kappa: np.ndarray
    alpha: np.ndarray
    fz: np.ndarray
    roll: np.ndarray
    fx: np.ndarray
    fy: np.ndarray
    wheel: np.ndarray
    heave: np.ndarray


@dataclass(frozen=True)
class TireFit:
    coef: dict[str, float]  # the 17 keys and the 2 camber ones
    rms_fx: float  # [N] on the fitted samples
    rms_fy: float
    samples: int
    at_bound: tuple[str, ...]  # coefficients that ended on a bound
    success: bool


def mf(c: dict[str, float], kappa, alpha, fz, roll) -> tuple[np.ndarray, np.ndarray]:
    """(Fx0, Fy0) [N] of the tire model (module docstring), vectorised."""
    fz = np.maximum(fz, 0.0)
    fzn = c["nominal_load"]
    dfz = (fz - fzn) / fzn
    dx = np.maximum(c["peak_x"] * (1.0 + c["load_peak_x"] * dfz), 0.05)
    dy = np.maximum(c["peak_y"] * (1.0 + c["load_peak_y"] * dfz), 0.05)
    cx, ex, cy, ey = c["shape_x"], c["curvature_x"], c["shape_y"], c["curvature_y"]
    bk = c["stiffness_x"] / (cx * dx) * kappa
    ba = c["stiffness_y"] * (1.0 + c["load_stiffness_y"] * dfz) / (cy * dy) * alpha
    fx0 = dx * np.sin(cx * np.arctan(bk - ex * (bk - np.arctan(bk))))
    fy0 = dy * np.sin(cy * np.arctan(ba - ey * (ba - np.arctan(ba))))
    gx = np.cos(c["comb_cx"] * np.arctan(c["comb_bx"] * alpha))
    gy = np.cos(c["comb_cy"] * np.arctan(c["comb_by"] * kappa))
    return fz * fx0 * gx, fz * (fy0 * gy + c["camber_roll"] * roll)


def camber_forces(c: dict[str, float], wheel: np.ndarray, heave: np.ndarray) -> np.ndarray:
    """Fy [N] of the camber of the axles' travel (``ekf_model.camber_heave``): the axle's
    coefficient times its mean load change ``heave`` [N], the right wheels' negated; 0 where
    ``c`` has no such keys (a drive's calibration)."""
    k = np.where(wheel < 2, c.get(CAMBER_HEAVE[0], 0.0), c.get(CAMBER_HEAVE[1], 0.0))
    return np.where(wheel % 2 == 0, 1.0, -1.0) * k * heave


def wheel_positions(base: VehicleParams) -> np.ndarray:
    """(4, 2) contact-point (x, y) [m] from the CG; left wheels at y = +E (ISO)."""
    ef, er = base.half_track_front, base.half_track_rear
    return np.array([[base.lf, ef], [base.lf, -ef], [-base.lr, er], [-base.lr, -er]])


def slips(truth: np.ndarray, base: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(kappa (n, 4), alpha (n, 4)) from truth rows, as the ECU forms them from its state."""
    vx, vy, r = truth[:, T.VX, None], truth[:, T.VY, None], truth[:, T.YAW_RATE, None]
    xy = wheel_positions(base)
    d = truth[:, T.DELTA : T.DELTA + 4]
    vxb = vx - r * xy[:, 1]
    vyb = vy + r * xy[:, 0]
    v_lon = vxb * np.cos(d) + vyb * np.sin(d)
    v_lat = -vxb * np.sin(d) + vyb * np.cos(d)
    den = np.maximum(np.abs(v_lon), base.slip_speed_min)
    radius = np.asarray(base.rolling_radius)
    kappa = (truth[:, T.OMEGA : T.OMEGA + 4] * radius - v_lon) / den
    return kappa, np.arctan(-v_lat / den)


def samples(
    tables: Sequence[RunTable], base: VehicleParams, static: np.ndarray, stride: int = 1
) -> TireSamples:
    """The stacked per-wheel samples of the scored rows of ``tables``; ``static`` (4,) [N]:
    the static loads (the load model's c0, as the ECU takes them)."""
    parts: list[list[np.ndarray]] = [[], [], [], [], [], [], [], []]
    for tb in tables:
        rows = np.flatnonzero(scored_rows(tb))[::stride]
        tr = tb.truth[rows]
        kappa, alpha = slips(tr, base)
        roll = np.repeat(tr[:, T.ROLL, None], 4, axis=1)
        fz = tr[:, T.FZ : T.FZ + 4]
        axle = 0.5 * (fz[:, 0::2] + fz[:, 1::2] - static[0::2] - static[1::2])  # (n, 2)
        heave = np.repeat(axle, 2, axis=1)
        wheel = np.broadcast_to(np.arange(4), fz.shape)
        for lst, arr in zip(
            parts,
            (kappa, alpha, fz, roll, tr[:, T.FX : T.FX + 4], tr[:, T.FY : T.FY + 4], wheel,
             heave),
            strict=True,
        ):  # fmt: skip
            lst.append(arr.T.ravel())
    return TireSamples(*(np.concatenate(p) if p else np.zeros(0) for p in parts))


def fit_samples(s: TireSamples, nominal_load: float) -> TireFit:
    """Bounded least squares of the 18 free coefficients on samples (module docstring)."""
    least_squares = require_scipy()
    if s.fx.size < 20 * len(FREE):
        raise UserError(f"too few tire samples to fit the tire model ({s.fx.size})")

    def unpack(v: np.ndarray) -> dict[str, float]:
        return {**dict(zip(FREE, (float(x) for x in v), strict=True)), "nominal_load": nominal_load}

    def residual(v: np.ndarray) -> np.ndarray:
        c = unpack(v)
        fx, fy = mf(c, s.kappa, s.alpha, s.fz, s.roll)
        fy = fy + camber_forces(c, s.wheel, s.heave)
        return np.concatenate([(fx - s.fx) / SCALE, (fy - s.fy) / SCALE])

    lo = np.array([BOUNDS[k][0] for k in FREE])
    x0 = np.array([BOUNDS[k][1] for k in FREE])
    hi = np.array([BOUNDS[k][2] for k in FREE])
    res = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", max_nfev=MAX_NFEV)
    coef = unpack(res.x)
    fx, fy = mf(coef, s.kappa, s.alpha, s.fz, s.roll)
    fy = fy + camber_forces(coef, s.wheel, s.heave)
    span = hi - lo
    edge = tuple(
        k for k, x, a, b, w in zip(FREE, res.x, lo, hi, span, strict=True)
        if min(x - a, b - x) < 1e-6 * w
    )  # fmt: skip
    return TireFit(
        coef=coef,
        rms_fx=float(np.sqrt(np.mean((fx - s.fx) ** 2))),
        rms_fy=float(np.sqrt(np.mean((fy - s.fy) ** 2))),
        samples=int(s.fx.size),
        at_bound=edge,
        success=bool(res.success),
    )


def fit_tire(
    tables: Sequence[RunTable], base: VehicleParams, nominal_load: float, static: np.ndarray
) -> TireFit:
    """The tire model of the training runs (module docstring); ``static``: the static loads."""
    return fit_samples(samples(tables, base, static, STRIDE), nominal_load)


def force_errors(s: TireSamples, coef: dict[str, float]) -> dict[str, float]:
    """RMS error [N] and relative RMS error (|truth| > REL_FLOOR) of Fx and Fy."""
    fx, fy = mf(coef, s.kappa, s.alpha, s.fz, s.roll)
    fy = fy + camber_forces(coef, s.wheel, s.heave)
    out: dict[str, float] = {}
    for name, est, true in (("fx", fx, s.fx), ("fy", fy, s.fy)):
        e = est - true
        out[f"{name}_rms"] = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
        big = np.abs(true) > REL_FLOOR
        out[f"{name}_rel"] = (
            float(np.sqrt(np.mean(e[big] ** 2) / np.mean(true[big] ** 2)))
            if big.any()
            else float("nan")
        )
    return out
