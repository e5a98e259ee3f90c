"""Fit the Burckhardt friction curve (paper eq. 13) to samples of mu against slip.

    mu(g) = c1 (1 - exp(-c2 g)) - c3 g

``fit_burckhardt(slip, mu)`` returns the coefficients and the fit quality (RMS, max error, R^2).
Samples may come from a tire model (``vecu tirefit --commonroad-vehicle N`` uses the CommonRoad
Magic Formula) or from logs (a CSV of slip, mu). Slip and mu are taken as magnitudes: the
Burckhardt curve of the paper is odd-symmetric through its use of g_l / g and g_t / g (eq. 15).
``fit_burckhardt_combined(g_l, g_t, mu_x, mu_y)`` fits the same three coefficients to combined-
slip samples through the paper's eq. 15 (mu_x = g_l / g mu(g), mu_y = g_t / g mu(g)): the way
the observer uses the curve, so a tire whose forces interact differently under combined slip
(e.g. the Magic Formula's weighting functions) is matched where the observer works.
A calibration tool, not ECU code: it needs scipy, an optional dependency (``pip install
"vecu[fit]"``), imported only when a fit runs (``require_scipy``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify import require_scipy

# Bounds of the fitted coefficients (the same ranges the parameter loader accepts).
C_LOW = (0.05, 0.5, 0.0)
C_HIGH = (3.0, 500.0, 2.0)
MIN_SLIP_SPAN = 1e-6  # [-] a narrower span carries no curve (and breaks the initial line fit)


@dataclass(frozen=True)
class BurckhardtFit:
    """Fitted coefficients and fit quality over the samples used."""

    c1: float
    c2: float
    c3: float
    rms: float  # [-] RMS of mu residuals
    max_error: float  # [-] max |mu residual|
    r2: float  # [-] coefficient of determination
    n: int  # samples used
    slip_max: float  # [-] largest slip in the samples

    @property
    def slip_peak(self) -> float:
        """Slip of the friction peak, ln(c1 c2 / c3) / c2 (inf without a peak)."""
        if self.c3 <= 0.0 or self.c1 * self.c2 <= self.c3:
            return float("inf")
        return float(np.log(self.c1 * self.c2 / self.c3) / self.c2)

    @property
    def mu_peak(self) -> float:
        """Friction coefficient at the peak."""
        g = min(self.slip_peak, self.slip_max)
        return float(burckhardt(np.array([g]), self.c1, self.c2, self.c3)[0])

    def toml_lines(self, axle: str = "") -> list[str]:
        """Lines to paste into the [tire] table of a parameter file."""
        note = f" ({axle})" if axle else ""
        return [
            f"c1 = {self.c1:.5g}   # [-] Burckhardt, fitted{note}: RMS {self.rms:.4f}, "
            f"max {self.max_error:.4f}, R^2 {self.r2:.5f}",
            f"c2 = {self.c2:.5g}   # [-]",
            f"c3 = {self.c3:.5g}   # [-]",
        ]


def burckhardt(g: np.ndarray, c1: float, c2: float, c3: float) -> np.ndarray:
    """mu(g) of eq. 13 (vectorised)."""
    return c1 * (1.0 - np.exp(-c2 * g)) - c3 * g


def fit_burckhardt(
    slip: np.ndarray, mu: np.ndarray, weights: np.ndarray | None = None
) -> BurckhardtFit:
    """Least-squares fit of c1 c2 c3 to (|slip|, |mu|) samples.

    Raises ValueError for fewer than 3 finite samples or samples that carry no curve.
    """
    g = np.abs(np.asarray(slip, dtype=np.float64))
    m = np.abs(np.asarray(mu, dtype=np.float64))
    if g.shape != m.shape or g.ndim != 1:
        raise ValueError("slip and mu must be 1-D arrays of the same length")
    ok = np.isfinite(g) & np.isfinite(m)
    wts = np.ones_like(g) if weights is None else np.asarray(weights, dtype=np.float64)
    g, m, wts = g[ok], m[ok], wts[ok]
    if g.size < 3 or np.ptp(g) < MIN_SLIP_SPAN or m.max() <= 0.0:
        raise ValueError(
            f"need at least 3 finite samples spanning a range of slip (>= {MIN_SLIP_SPAN:g}) "
            "with mu > 0"
        )
    # Initial guess: c1 ~ peak mu, c2 from the initial slope c1 c2 ~ dmu/dg near 0, small c3.
    order = np.argsort(g)
    gs, ms = g[order], m[order]
    small = gs <= gs[0] + 0.2 * (gs[-1] - gs[0]) + 1e-12
    slope = max(float(np.polyfit(gs[small], ms[small], 1)[0]) if small.sum() >= 2 else 20.0, 1.0)
    c1_0 = float(np.clip(ms.max(), C_LOW[0], C_HIGH[0]))
    x0 = np.clip([c1_0, slope / c1_0, 0.1], C_LOW, C_HIGH)
    sw = np.sqrt(wts)

    def resid(c: np.ndarray) -> np.ndarray:
        return sw * (burckhardt(g, c[0], c[1], c[2]) - m)

    c = _solve(resid, x0)
    err = burckhardt(g, *c) - m
    return _result(c, err, m, float(g.max()))


def _solve(resid: Callable[[np.ndarray], np.ndarray], x0: np.ndarray) -> tuple[float, float, float]:
    least_squares = require_scipy()
    best = None
    for c2_scale in (1.0, 0.5, 2.0):  # a few starts: the exponential makes the fit non-convex
        start = np.clip(x0 * [1.0, c2_scale, 1.0], C_LOW, C_HIGH)
        sol = least_squares(resid, start, bounds=(C_LOW, C_HIGH), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    c1, c2, c3 = (float(v) for v in best.x)
    return c1, c2, c3


def _result(
    c: tuple[float, float, float], err: np.ndarray, m: np.ndarray, gmax: float
) -> BurckhardtFit:
    ss_tot = float(np.sum((m - m.mean()) ** 2))
    r2 = 1.0 - float(np.sum(err**2)) / ss_tot if ss_tot > 0 else 1.0
    return BurckhardtFit(
        c1=c[0],
        c2=c[1],
        c3=c[2],
        rms=float(np.sqrt(np.mean(err**2))),
        max_error=float(np.max(np.abs(err))),
        r2=r2,
        n=int(err.size),
        slip_max=gmax,
    )


def combined_mu(
    g_l: np.ndarray, g_t: np.ndarray, c1: float, c2: float, c3: float
) -> tuple[np.ndarray, np.ndarray]:
    """(mu_x, mu_y) of eq. 15 divided by Fz: (g_l, g_t) / g mu(g), with the g = 0 limit."""
    g = np.hypot(g_l, g_t)
    safe = np.where(g > 1e-12, g, 1.0)
    mog = np.where(g > 1e-12, burckhardt(g, c1, c2, c3) / safe, c1 * c2 - c3)
    return g_l * mog, g_t * mog


def fit_burckhardt_combined(
    g_l: np.ndarray, g_t: np.ndarray, mu_x: np.ndarray, mu_y: np.ndarray
) -> BurckhardtFit:
    """Fit c1 c2 c3 to combined-slip samples through eq. 15 (magnitudes of all four inputs).

    The fit quality (RMS, max error, R^2) is over the stacked mu_x and mu_y residuals;
    ``slip_max`` is the largest resultant slip sampled.
    """
    gl = np.abs(np.asarray(g_l, dtype=np.float64))
    gt = np.abs(np.asarray(g_t, dtype=np.float64))
    mx = np.abs(np.asarray(mu_x, dtype=np.float64))
    my = np.abs(np.asarray(mu_y, dtype=np.float64))
    ok = np.isfinite(gl) & np.isfinite(gt) & np.isfinite(mx) & np.isfinite(my)
    gl, gt, mx, my = gl[ok], gt[ok], mx[ok], my[ok]
    g = np.hypot(gl, gt)
    if g.size < 3 or np.ptp(g) < MIN_SLIP_SPAN:
        raise ValueError(f"need at least 3 finite samples spanning a range of slip "
                         f"(>= {MIN_SLIP_SPAN:g})")  # fmt: skip
    m = np.hypot(mx, my)
    pure = fit_burckhardt(g, m)  # the resultant curve is a good start
    x0 = np.array([pure.c1, pure.c2, pure.c3])

    def resid(c: np.ndarray) -> np.ndarray:
        bx, by = combined_mu(gl, gt, c[0], c[1], c[2])
        return np.concatenate([bx - mx, by - my])

    c = _solve(resid, x0)
    bx, by = combined_mu(gl, gt, *c)
    return _result(c, np.concatenate([bx - mx, by - my]), np.concatenate([mx, my]), float(g.max()))
