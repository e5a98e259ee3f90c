"""The tire's longitudinal curve from the drive's firm brakings and drives (issue 22).

What the ekf needs beyond the slip stiffness is the curve's shape up to where a manoeuvre
takes the tires: in a 0.75 g braking the rear axle of a passenger car runs at 8-12 % slip,
far beyond the linear range the slip stiffness describes. A drive with one firm straight
braking (0.8 g) shows that part of the curve, without truth.

Samples (``slip.axle_rows``, straight rows, per axle): braking, the front axle's force
b M a and the rear's (1 - b) M a (b the brake balance of the linear rows), on the axle loads
of the prior load model, against each axle's slip to the IMU's speed reference; drive, the
driven axle's force M a against its slip to the free axle. Each row gives mu = F / Fz at
kappa, for one wheel of the axle (F / 2, Fz / 2: straight, left and right alike).

Model: the ekf's own tire model in pure slip (``tools.identify.tire_ekf.mf``, alpha = 0), with
the prior's load sensitivity. Free: peak_x D, shape_x C, curvature_x E and stiffness_x K
(B = K / (C D)). Fit: the maximum a posteriori of

    sum_rows ((mu_model - mu_obs) / SIGMA_MU)^2 / EFFECTIVE + sum_keys ((p - p0) / s0)^2

(bounded least squares, ``tools.identify.tire_ekf.BOUNDS``): the rows' scatter ``SIGMA_MU``,
``EFFECTIVE`` consecutive rows counted as one (they share the reference's drift and the
filters), and the prior ``PRIOR_SIGMA`` around ``priors.TIRE_PRIOR``. Where the drive has
rows to the curve's knee the data win; beyond the hardest row the shape is the prior's
continuation, which the uncertainty says. The 1-sigma of each key is from the Jacobian at
the optimum (the inverse of J^T J of the weighted residuals).

The curve is fitted only when the drive holds ``MIN_FIRM`` rows with |mu| above
``MU_FIRM`` (about half a dry road's friction peak); otherwise the shape stays the prior's
and the calibration says what to drive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.slip import AxleRows
from vecu.tools.identify.tire_ekf import BOUNDS, mf

KEYS = ("peak_x", "shape_x", "curvature_x", "stiffness_x")
UNITS = {"peak_x": "[-]", "shape_x": "[-]", "curvature_x": "[-]", "stiffness_x": "[1/unit slip]"}
# 1 sigma of the prior: dry-asphalt passenger tires (peak 0.9-1.3, shape 1.3-1.9); the
# stiffness is the data's (a broad prior: the linear rows fix it)
PRIOR_SIGMA = {"peak_x": 0.25, "shape_x": 0.3, "curvature_x": 0.5, "stiffness_x": 10.0}
SIGMA_MU = 0.05  # [-] a row's scatter of mu (speed reference, pitch, load model)
EFFECTIVE = 10  # [rows]
MU_FIRM = 0.45  # [-]
MIN_FIRM = 30  # rows
MAX_NFEV = 200


@dataclass(frozen=True)
class CurveFit:
    values: dict[str, float] | None  # the KEYS, or None: too few firm rows
    sigmas: dict[str, float]  # 1 sigma per key
    rows: int  # rows fitted
    firm_rows: int  # rows with |mu| > MU_FIRM
    mu_max: float  # [-] the hardest row's |mu| (95th percentile of the firm rows)
    rms: float  # [-] RMS of mu_model - mu_obs on the rows


def samples(rows: AxleRows, balance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kappa, mu, wheel load [N]) of every row, both axles stacked (module docstring)."""
    m = rows.mass
    kappa = np.concatenate([rows.brake_kf, rows.brake_kr, rows.drive_kappa])
    force = np.concatenate(
        [balance * m * rows.brake_a, (1.0 - balance) * m * rows.brake_a, m * rows.drive_a]
    )
    fz = np.concatenate([rows.brake_fzf, rows.brake_fzr, rows.drive_fz])
    ok = np.isfinite(kappa) & np.isfinite(force) & (fz > 0.0)
    return kappa[ok], force[ok] / fz[ok], fz[ok] / 2.0


def fit_curve(rows: AxleRows, balance: float, nominal_load: float) -> CurveFit:
    """The MAP fit of the KEYS (module docstring)."""
    from vecu.tools.identify import require_scipy

    kappa, mu, fz = samples(rows, balance)
    firm = np.abs(mu) > MU_FIRM
    mu_max = float(np.percentile(np.abs(mu[firm]), 95)) if firm.any() else 0.0
    if int(firm.sum()) < MIN_FIRM:
        return CurveFit(None, {}, int(mu.size), int(firm.sum()), mu_max, float("nan"))
    least_squares = require_scipy()
    base = dict(priors.TIRE_PRIOR) | {"nominal_load": nominal_load}
    p0 = np.array([base[k] for k in KEYS])
    s0 = np.array([PRIOR_SIGMA[k] for k in KEYS])
    w = 1.0 / (SIGMA_MU * np.sqrt(EFFECTIVE))
    zero = np.zeros_like(kappa)

    def model(v: np.ndarray) -> np.ndarray:
        c = base | dict(zip(KEYS, (float(x) for x in v), strict=True))
        return mf(c, kappa, zero, fz, zero)[0] / fz

    def residual(v: np.ndarray) -> np.ndarray:
        return np.concatenate([(model(v) - mu) * w, (v - p0) / s0])

    lo = np.array([BOUNDS[k][0] for k in KEYS])
    hi = np.array([BOUNDS[k][2] for k in KEYS])
    res = least_squares(residual, np.clip(p0, lo, hi), bounds=(lo, hi), max_nfev=MAX_NFEV)
    try:
        cov = np.linalg.inv(res.jac.T @ res.jac)
        sig = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        sig = s0.copy()
    return CurveFit(
        values={k: float(x) for k, x in zip(KEYS, res.x, strict=True)},
        sigmas={k: float(x) for k, x in zip(KEYS, sig, strict=True)},
        rows=int(mu.size),
        firm_rows=int(firm.sum()),
        mu_max=mu_max,
        rms=float(np.sqrt(np.mean((model(res.x) - mu) ** 2))),
    )
