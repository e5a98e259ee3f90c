"""Fit of the rolling radius from free-rolling stretches (a check of the base's [wheels]).

Model: a wheel that carries no longitudinal force rolls without slip, w R = v_lon, with w
its speed [rad/s], v_lon its contact point's speed along the wheel [m/s] (``tire.slips``)
and R the rolling radius [m] the ECU uses in its slip (eq. 4).
Method: per wheel, the rows where |Fx| < ``FREE_SHARE`` Fz, the road wheel nearly straight
(|delta| < ``MAX_DELTA``) and v_lon > ``MIN_SPEED``; R = <v_lon, w> / <w, w> (least squares
through the origin). The estimator's parameters have no radius of their own: the result is
reported beside the base file's ``rolling_radius`` (the tire fit uses the base's, the one the
ECU will use; a difference beyond ``WARN_SHARE`` is worth a look at the base file).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.plant import truth as T
from vecu.tools.identify.loads import scored_rows
from vecu.tools.identify.table import RunTable
from vecu.tools.identify.tire_ekf import wheel_positions

FREE_SHARE = 0.02  # [-] |Fx| / Fz below: free rolling
MAX_DELTA = 0.01  # [rad]
MIN_SPEED = 3.0  # [m/s]
MIN_ROWS = 20
WARN_SHARE = 0.005  # [-] relative difference to the base worth a warning


@dataclass(frozen=True)
class RadiusFit:
    radius: tuple[float, ...]  # [m] per wheel (NaN: too few free-rolling rows)
    rows: tuple[int, ...]
    base: tuple[float, ...]  # [m] the base file's rolling radius

    @property
    def worst_share(self) -> float:
        """Largest |R_fit / R_base - 1| over the wheels fitted (NaN if none)."""
        d = [abs(r / b - 1.0) for r, b in zip(self.radius, self.base, strict=True) if r == r]
        return max(d) if d else float("nan")


def wheel_long_speed(truth: np.ndarray, base: VehicleParams) -> np.ndarray:
    """(n, 4) v_lon [m/s] of each wheel's contact point along the wheel."""
    xy = wheel_positions(base)
    vx, vy, r = truth[:, T.VX, None], truth[:, T.VY, None], truth[:, T.YAW_RATE, None]
    d = truth[:, T.DELTA : T.DELTA + 4]
    return (vx - r * xy[:, 1]) * np.cos(d) + (vy + r * xy[:, 0]) * np.sin(d)


def fit_radius(tables: Sequence[RunTable], base: VehicleParams) -> RadiusFit:
    """Per-wheel rolling radius of the free-rolling rows (module docstring)."""
    num = np.zeros(4)
    den = np.zeros(4)
    rows = np.zeros(4, dtype=int)
    for tb in tables:
        tr = tb.truth[scored_rows(tb)]
        v = wheel_long_speed(tr, base)
        w = tr[:, T.OMEGA : T.OMEGA + 4]
        free = (
            (np.abs(tr[:, T.FX : T.FX + 4]) < FREE_SHARE * np.maximum(tr[:, T.FZ : T.FZ + 4], 0))
            & (np.abs(tr[:, T.DELTA : T.DELTA + 4]) < MAX_DELTA)
            & (v > MIN_SPEED)
        )
        num += np.sum(np.where(free, v * w, 0.0), axis=0)
        den += np.sum(np.where(free, w * w, 0.0), axis=0)
        rows += free.sum(axis=0)
    radius = tuple(
        float(n / d) if k >= MIN_ROWS and d > 0 else float("nan")
        for n, d, k in zip(num, den, rows, strict=True)
    )
    return RadiusFit(radius=radius, rows=tuple(int(k) for k in rows), base=base.rolling_radius)
