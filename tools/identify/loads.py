"""Fit of the ekf mode's load model: 11 coefficients per wheel ([estimator.loads]).

Model (``ecu.observer.ekf_model.wheel_load_dynamic``), per wheel, in N:

    Fz = c0 + c1 ax + c2 axf + c3 ay + c4 ayf + c5 axf'/w_p + c6 ayf'/w_r
            + c7 ayf |ayf| + c8 axf ayf + c9 h + c10 h'/w_h

ax, ay the kinematic accelerations [m/s^2], axf, ayf the same through the fitted pitch and
roll filters (``tools.identify.suspension``) and axf', ayf' their rates [m/s^3], h the square
ay^2 through the heave filter (w_h, zeta_h) and h' its rate: c0 the static load [N], c1..c4 the
direct and the lagged (suspension) transfer [N per m/s^2], c5, c6 the dampers' share, c7, c8
the nonlinearity (the prototype's ``ident2.py``, kind 2), c9, c10 the body's heave (the
jacking forces of the lateral forces, and its bounce after a steering reversal).

Method: for each node of a grid over the heave filter's (w_h, zeta_h) (``HEAVE_W``,
``HEAVE_Z``), ordinary least squares of the truth Fz on the 11 features, per wheel, over every
scored row of the training runs (the first ``WARMUP`` s of each run skipped); the node with the
smallest RMS residual (pooled over the wheels) wins. The truth is
the one of the NEXT cycle (``LEAD``): the ECU's cycle at t runs on the inputs sampled at t
and what it sends is its estimate for t + 10 ms (``tools.rig.embedded``, ALIGN_CYCLES), so the
model is fitted to predict the load of that instant. (Fitted on the same instant instead, the
ECU's loads lagged by one cycle: 12 daN of the worst error on a sine with dwell, where the
load of the outer front wheel moves 12 kN/s.) The intercept c0
is fitted with the rest: the static loads are the model at rest (``tools.identify.static``
reports them per axle and checks them against the quiet stretches of the runs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.plant import truth as T
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.filters import second_order
from vecu.tools.identify.suspension import WARMUP, SuspensionFit
from vecu.tools.identify.table import RunTable, held

N_LOAD = 11
LEAD = 1  # [cycles] the load model's features at cycle k predict the truth at k + LEAD
FEATURES = (
    "1", "ax", "axf", "ay", "ayf", "axf'/wp", "ayf'/wr", "ayf|ayf|", "axf ayf", "h", "h'/wh",
)  # fmt: skip
HEAVE_W = np.round(np.arange(3.0, 30.0, 1.0), 6)  # [rad/s] grid of the heave filter
HEAVE_Z = np.round(np.concatenate([[0.02, 0.03, 0.04], np.arange(0.05, 1.0, 0.05)]), 6)  # [-]
HEAVE_DEFAULT = (10.0, 0.3)  # (w_h, zeta_h) where no fit chose them (ekf_params' defaults)


@dataclass(frozen=True)
class LoadFit:
    coef: np.ndarray  # (4, 11) FL, FR, RL, RR
    rms: np.ndarray  # (4,) [N] residual on the training rows
    rows: int
    heave: tuple[float, float] = HEAVE_DEFAULT  # (w_h [rad/s], zeta_h [-]) of the heave filter
    heave_at_edge: bool = False  # the optimum sits on the grid's border


def features(
    ax: np.ndarray, ay: np.ndarray, susp: SuspensionFit, heave: tuple[float, float] = HEAVE_DEFAULT
) -> np.ndarray:
    """(n, 11) features of the load model from the kinematic ax, ay of one run."""
    r, p = susp.roll, susp.pitch
    ay_held = held(ay)
    axf, axd = second_order(held(ax), p.frequency, p.damping)
    ayf, ayd = second_order(ay_held, r.frequency, r.damping)
    h, hd = second_order(ay_held * ay_held, heave[0], heave[1])
    return np.column_stack(
        [
            np.ones_like(axf),
            ax,
            axf,
            ay,
            ayf,
            axd / p.frequency,
            ayd / r.frequency,
            ayf * np.abs(ayf),
            axf * ayf,
            h,
            hd / heave[0],
        ]
    )


def scored_rows(tb: RunTable) -> np.ndarray:
    """Rows of a run the fits and the scores use: complete truth after the warm-up."""
    ok = tb.complete()
    ok[: round(WARMUP / 0.01)] = False
    return ok


def ahead(tb: RunTable) -> tuple[np.ndarray, np.ndarray]:
    """(rows k whose features and truth LEAD cycles later are both scored, the truth Fz
    (n, 4) LEAD cycles after each row (the last LEAD rows repeat the last truth))."""
    ok = scored_rows(tb)
    pair = np.zeros_like(ok)
    pair[:-LEAD] = ok[:-LEAD] & ok[LEAD:]
    fz = tb.truth[:, T.FZ : T.FZ + 4]
    later = np.concatenate([fz[LEAD:], np.repeat(fz[-1:], LEAD, axis=0)])
    return pair, later


def design(
    tables: Sequence[RunTable], susp: SuspensionFit, heave: tuple[float, float] = HEAVE_DEFAULT
) -> tuple[np.ndarray, np.ndarray]:
    """(A (n, 11), Fz (n, 4)) over the scored rows of ``tables``, Fz ``LEAD`` cycles later."""
    a_rows, y_rows = [], []
    for tb in tables:
        ok, later = ahead(tb)
        a_rows.append(features(tb.truth[:, T.AX], tb.truth[:, T.AY], susp, heave)[ok])
        y_rows.append(later[ok])
    return np.concatenate(a_rows), np.concatenate(y_rows)


def fit_loads(tables: Sequence[RunTable], susp: SuspensionFit) -> LoadFit:
    """Grid over the heave filter, least squares per wheel at each node (module docstring)."""
    a, y = design(tables, susp)  # the heave columns are replaced at each node below
    if a.shape[0] < 10 * N_LOAD:
        raise UserError(f"too few rows with truth to fit the load model ({a.shape[0]})")
    squares = [held(tb.truth[:, T.AY]) ** 2 for tb in tables]
    rows = [ahead(tb)[0] for tb in tables]
    best = None
    for w in HEAVE_W:
        for z in HEAVE_Z:
            pairs = zip(squares, rows, strict=True)
            heave = np.concatenate([np.column_stack(second_order(q, w, z))[ok] for q, ok in pairs])
            a[:, 9], a[:, 10] = heave[:, 0], heave[:, 1] / w
            coef, *_ = np.linalg.lstsq(a, y, rcond=None)
            rms = np.sqrt(np.mean((a @ coef - y) ** 2, axis=0))
            if best is None or float(np.mean(rms**2)) < best[0]:
                best = (float(np.mean(rms**2)), float(w), float(z), coef, rms, a[:, 9:].copy())
    _, w, z, coef, rms, columns = best
    a[:, 9:] = columns  # the design matrix at the chosen node
    if np.linalg.matrix_rank(a) < N_LOAD:
        raise UserError(
            "the runs do not excite every term of the load model (braking, driving and "
            "cornering are needed); use the declared training scenarios or a richer log"
        )
    edge = w in (HEAVE_W[0], HEAVE_W[-1]) or z in (HEAVE_Z[0], HEAVE_Z[-1])
    return LoadFit(
        coef=coef.T.copy(), rms=rms, rows=int(a.shape[0]), heave=(w, z), heave_at_edge=edge
    )


def predict(tb: RunTable, susp: SuspensionFit, fit: LoadFit) -> np.ndarray:
    """(n, 4) loads [N] of the model on one run's kinematic accelerations (clamped >= 0):
    row k is the model's load for the instant of row k + LEAD (compare with ``ahead``)."""
    f = features(tb.truth[:, T.AX], tb.truth[:, T.AY], susp, fit.heave)
    return np.maximum(f @ fit.coef.T, 0.0)
