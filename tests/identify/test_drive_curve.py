"""The longitudinal tire curve from a drive's firm brakings (``tools.identify.drive.curve``).

Pass criteria, on axle rows made from a known curve (the truth-identified file of CommonRoad
vehicle 2, whose peak, shape and curvature differ from the prior's) with the scatter a drive
has:
  * brakings to 0.85 g: the fitted curve is within 0.03 of the known one's mu at every
    row's slip and load, and its stiffness within 5 %;
  * brakings to 0.3 g only: no curve is fitted (the shape stays the prior's), the rows are
    counted;
  * the fit reads the rows' force through the brake balance: the same rows read with a
    balance 0.1 off give another curve (the front's and rear's samples no longer agree).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.curve import MIN_FIRM, fit_curve
from vecu.tools.identify.drive.slip import AxleRows
from vecu.tools.identify.tire_ekf import mf

pytest.importorskip("scipy")

# the known curve: vehicle 2's peak, shape, curvature and stiffness, the load sensitivity the
# fit assumes (the prior's: no drive of one car's weight shows it)
TIRE = tomllib.loads(Path("ecu/observer/params/cr_vehicle2.toml").read_text())["estimator"][
    "tire"
] | {"load_peak_x": priors.TIRE_PRIOR["load_peak_x"]}
MASS, H_L = 1100.0, 0.58 / 2.58  # [kg], CG height over wheelbase
F0, R0 = 5900.0, 4890.0  # [N] static axle loads
BALANCE = 0.66


def _kappa_of(mu: np.ndarray, fz_wheel: np.ndarray) -> np.ndarray:
    """The slip (< 0, braking) where the known curve gives ``mu``, on its rising branch."""
    grid = -np.linspace(0.0, 0.25, 5001)
    out = np.empty_like(mu)
    for i, (m, fz) in enumerate(zip(mu, fz_wheel, strict=True)):
        z = np.zeros_like(grid)
        curve = mf(TIRE, grid, z, np.full_like(grid, fz), z)[0] / fz
        top = int(np.argmin(curve))  # the peak (most negative)
        out[i] = np.interp(m, curve[: top + 1][::-1], grid[: top + 1][::-1])
    return out


def _rows(decels: np.ndarray, seed: int = 0) -> AxleRows:
    """Braking rows at ``decels`` [m/s^2] with 0.2 % slip and 2 % force scatter."""
    rng = np.random.default_rng(seed)
    a = -np.asarray(decels, float)
    fzf, fzr = F0 - MASS * H_L * a, R0 + MASS * H_L * a
    muf, mur = BALANCE * MASS * a / fzf, (1.0 - BALANCE) * MASS * a / fzr
    kf = _kappa_of(muf, fzf / 2.0) + rng.normal(0.0, 0.002, a.size)
    kr = _kappa_of(mur, fzr / 2.0) + rng.normal(0.0, 0.002, a.size)
    a_seen = a * (1.0 + rng.normal(0.0, 0.02, a.size))
    empty = np.zeros(0)
    return AxleRows(kf, kr, fzf, fzr, a_seen, empty, empty, empty, MASS, float(-a.min()), 0.0)


def test_a_firm_braking_gives_the_curve_up_to_its_knee():
    decels = np.concatenate([np.linspace(1.0, 8.3, 400), np.full(200, 8.3)])
    rows = _rows(decels)
    fit = fit_curve(rows, BALANCE, TIRE["nominal_load"])
    assert fit.values is not None and fit.firm_rows >= MIN_FIRM
    coef = TIRE | fit.values
    worst = 0.0
    for fz, kappa in ((rows.brake_fzf, rows.brake_kf), (rows.brake_fzr, rows.brake_kr)):
        z = np.zeros_like(kappa)  # the slips and loads the rows cover
        got, want = (mf(c, kappa, z, fz / 2.0, z)[0] / (fz / 2.0) for c in (coef, TIRE))
        worst = max(worst, float(np.max(np.abs(got - want))))
    assert worst < 0.03, (worst, fit.values)
    assert abs(fit.values["stiffness_x"] / TIRE["stiffness_x"] - 1.0) < 0.05, fit.values
    assert all(np.isfinite(s) and s > 0 for s in fit.sigmas.values()), fit.sigmas


def test_moderate_brakings_leave_the_shape_to_the_prior():
    fit = fit_curve(_rows(np.linspace(1.0, 3.0, 400)), BALANCE, TIRE["nominal_load"])
    assert fit.values is None and fit.rows == 800 and fit.firm_rows < MIN_FIRM


def test_the_balance_splits_the_force_between_the_axles():
    rows = _rows(np.concatenate([np.linspace(1.0, 8.3, 400), np.full(200, 8.3)]))
    right = fit_curve(rows, BALANCE, TIRE["nominal_load"])
    wrong = fit_curve(rows, BALANCE + 0.1, TIRE["nominal_load"])
    assert right.values is not None and wrong.values is not None
    assert wrong.rms > 1.5 * right.rms, (wrong.rms, right.rms)
