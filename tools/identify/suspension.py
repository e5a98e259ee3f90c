"""Fit of the roll and pitch filters of the ekf mode's load model ([estimator.suspension]).

Model (``ecu.observer.ekf_model``): the body's roll follows the lateral acceleration through
a unity-gain second-order filter, and its pitch the longitudinal one,

    roll  =  k_roll  F(ay; w_r, zeta_r)          [rad], right side down in a left turn
    pitch = -k_pitch F(ax; w_p, zeta_p)          [rad], nose down when braking (ISO 8855)

F the ECU's discrete filter (``tools.identify.filters``), ax, ay the kinematic accelerations
of the CG [m/s^2], w [rad/s], zeta [-], k [rad per m/s^2].

Method (as the prototype's ``ident.py``): a grid over (w, zeta); for each node the gradient
is the least-squares slope through the origin, k = <F, y> / <F, F>, and the node with the
smallest RMS residual wins; then a finer grid around it (a tenth of the step). The truth's
first ``WARMUP`` seconds are not scored (the filter starts at rest at the first sample).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.plant import truth as T
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.filters import filtered
from vecu.tools.identify.table import RunTable, held

WARMUP = 0.5  # [s] not scored at the start of each run
W_GRID = (4.0, 30.0, 0.5)  # [rad/s] first, last (excl.), step
Z_GRID = (0.05, 1.0, 0.05)  # [-]
MIN_TILT = 1e-3  # [rad] a run set whose RMS roll (pitch) is below this cannot fit it


@dataclass(frozen=True)
class FilterFit:
    """One axis: frequency [rad/s], damping [-], gradient [rad per m/s^2], RMS residual [rad]."""

    frequency: float
    damping: float
    gradient: float
    rms: float
    at_edge: bool  # the optimum sits on the grid's border (widen the grid or check the data)


@dataclass(frozen=True)
class SuspensionFit:
    roll: FilterFit
    pitch: FilterFit


def _series(tables: Sequence[RunTable], acc: int, tilt: int, sign: float):
    """(acceleration per run, target tilt per run, mask per run) over usable rows."""
    accs, ys, masks = [], [], []
    for tb in tables:
        ok = tb.complete()
        a = held(tb.truth[:, acc])
        ok[: round(WARMUP / 0.01)] = False
        accs.append(a)
        ys.append(sign * np.nan_to_num(tb.truth[:, tilt]))
        masks.append(ok)
    return accs, ys, masks


def _score(accs, ys, masks, w: float, z: float) -> tuple[float, float]:
    """(rms, gradient) at one grid node."""
    xs = np.concatenate([filtered(a, w, z)[m] for a, m in zip(accs, masks, strict=True)])
    y = np.concatenate([yy[m] for yy, m in zip(ys, masks, strict=True)])
    xx = float(xs @ xs)
    k = float(xs @ y) / xx if xx > 0.0 else 0.0
    return float(np.sqrt(np.mean((y - k * xs) ** 2))), k


def fit_filter(tables: Sequence[RunTable], acc: int, tilt: int, sign: float) -> FilterFit:
    """Fit one axis (module docstring); ``sign`` -1 for pitch (nose down on braking)."""
    accs, ys, masks = _series(tables, acc, tilt, sign)
    n = sum(int(m.sum()) for m in masks)
    if n == 0:
        raise UserError("no usable rows with truth to fit the suspension filters")
    y_all = np.concatenate([yy[m] for yy, m in zip(ys, masks, strict=True)])
    axis = "roll" if tilt == T.ROLL else "pitch"
    if float(np.sqrt(np.mean(y_all**2))) < MIN_TILT:
        raise UserError(
            f"the runs hardly {axis} the body (RMS below {MIN_TILT} rad); "
            f"drive with more {'lateral' if axis == 'roll' else 'longitudinal'} acceleration"
        )
    ws = np.arange(*W_GRID)
    zs = np.arange(*Z_GRID)
    best = (np.inf, 0.0, 0.0, 0.0)
    for w in ws:
        for z in zs:
            e, k = _score(accs, ys, masks, float(w), float(z))
            if e < best[0]:
                best = (e, float(w), float(z), k)
    edge = best[1] in (ws[0], ws[-1]) or best[2] in (zs[0], zs[-1])
    dw, dz = W_GRID[2], Z_GRID[2]
    for w in np.linspace(best[1] - dw, best[1] + dw, 11):
        for z in np.linspace(best[2] - dz, best[2] + dz, 11):
            if w <= 0.0 or z <= 0.0:
                continue
            e, k = _score(accs, ys, masks, float(w), float(z))
            if e < best[0]:
                best = (e, float(w), float(z), k)
    return FilterFit(
        frequency=best[1], damping=best[2], gradient=best[3], rms=best[0], at_edge=bool(edge)
    )


def fit_suspension(tables: Sequence[RunTable]) -> SuspensionFit:
    """Roll on ay and pitch on ax (module docstring)."""
    return SuspensionFit(
        roll=fit_filter(tables, T.AY, T.ROLL, 1.0),
        pitch=fit_filter(tables, T.AX, T.PITCH, -1.0),
    )


def tilt_error(tables: Sequence[RunTable], fit: SuspensionFit) -> dict[str, float]:
    """RMS error [rad] of the fitted roll and pitch on ``tables`` (scored rows)."""
    out = {}
    for name, f, acc, tilt, sign in (
        ("roll", fit.roll, T.AY, T.ROLL, 1.0),
        ("pitch", fit.pitch, T.AX, T.PITCH, -1.0),
    ):
        accs, ys, masks = _series(tables, acc, tilt, sign)
        errs = [
            (f.gradient * filtered(a, f.frequency, f.damping) - y)[m]
            for a, y, m in zip(accs, ys, masks, strict=True)
        ]
        e = np.concatenate(errs) if errs else np.zeros(0)
        out[name] = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
    return out
