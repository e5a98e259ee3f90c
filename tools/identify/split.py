"""Fit of the brake balance and the drive split (``brake_balance_front``, ``drive_share_front``).

Model: the two wheels of an axle share brake pressure and an open differential, and the
balance is fixed (the ekf mode's torque patterns, ``ecu.observer.ekf``), so during braking
the front axle's torque is a fixed share b of the total and during drive a share d:

    T_FL + T_FR = b (T_FL + T_FR + T_RL + T_RR) + a_b        (total < -TORQUE_MIN)
    T_FL + T_FR = d (sum of the four)           + a_d        (total > +TORQUE_MIN)

T the truth resultant wheel torques [N m]; the intercepts a absorb the rolling resistance
(part of T, nearly constant). Method: least squares of the front sum on the total (slope and
intercept) over the steady rows of each regime (|d total / dt| < ``RATE_MAX``: while the
driver goes from throttle to brake, the decaying drive and the rising brake torque overlap
and a "drive" row carries brake torque at the front; measured on vehicle 2: drive share 0.012
with them, 0.002 without, the rest being the rolling resistance moving with the load
transfer), the slope clipped to [0, 1]. A regime held at one level (relative spread of the
total below ``SPREAD_MIN``, e.g. one steady brake pedal) cannot separate slope and intercept:
then the slope goes through the origin (the ratio of the sums; its bias is the rolling
resistance over the torque, about 0.005 at 900 N m). Each regime needs ``MIN_ROWS`` rows (a
run set without braking or without drive cannot give that share).

Rolling resistance (``rolling_resistance_arm`` c = f_rr R [m]): the two wheels of an axle get
the same brake and drive torque, so what parts their resultant torques is their loads' rolling
resistance, T_L - T_R = -c (Fz_L - Fz_R): least squares through the origin over the scored rows
of both axles whose load difference exceeds ``DFZ_MIN`` (a straight run cannot give it: then 0,
no rolling resistance in the ECU's torques, as in files written before it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.plant import truth as T
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.loads import scored_rows
from vecu.tools.identify.table import CYCLE_S, RunTable

TORQUE_MIN = 200.0  # [N m] |total| above which a row is braking or drive
RATE_MAX = 1000.0  # [N m/s] steady rows only
MIN_ROWS = 20
SPREAD_MIN = 0.05  # [-] std / mean |total| below which the intercept is not fitted
DFZ_MIN = 200.0  # [N] left / right load difference of the rows the rolling resistance uses
ARM_MAX = 0.05  # [m] the schema's range of rolling_resistance_arm


@dataclass(frozen=True)
class ShareFit:
    share: float  # [-] front share of the total
    offset: float  # [N m] intercept (rolling resistance)
    rms: float  # [N m] residual of the front sum
    rows: int
    through_origin: bool  # one steady level: no intercept (module docstring)


@dataclass(frozen=True)
class RollingFit:
    arm: float  # [m] f_rr R
    rms: float  # [N m] residual of the left / right torque difference
    rows: int


@dataclass(frozen=True)
class SplitFit:
    brake: ShareFit
    drive: ShareFit
    rolling: RollingFit


def _totals(tables: Sequence[RunTable]) -> tuple[np.ndarray, np.ndarray]:
    fronts, totals = [], []
    for tb in tables:
        tq = tb.truth[:, T.TORQUE : T.TORQUE + 4]
        total = tq.sum(axis=1)
        steady = np.abs(np.gradient(total, CYCLE_S)) < RATE_MAX if total.size > 1 else total == 0
        ok = scored_rows(tb) & steady
        fronts.append(tq[ok, 0] + tq[ok, 1])
        totals.append(total[ok])
    if not totals:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(fronts), np.concatenate(totals)


def fit_share(front: np.ndarray, total: np.ndarray, regime: str) -> ShareFit:
    """Slope and intercept of ``front`` on ``total`` (module docstring)."""
    if front.size < MIN_ROWS:
        raise UserError(
            f"the runs have too little {regime} (|total wheel torque| > {TORQUE_MIN:g} N m in "
            f"{front.size} rows, {MIN_ROWS} needed) to fit the {regime} share"
        )
    steady_level = float(np.std(total)) < SPREAD_MIN * float(np.mean(np.abs(total)))
    if steady_level:
        slope, offset = float(front @ total) / float(total @ total), 0.0
    else:
        a = np.column_stack([total, np.ones_like(total)])
        (slope, offset), *_ = np.linalg.lstsq(a, front, rcond=None)
    share = float(np.clip(slope, 0.0, 1.0))
    rms = float(np.sqrt(np.mean((share * total + offset - front) ** 2)))
    return ShareFit(
        share=share,
        offset=float(offset),
        rms=rms,
        rows=int(front.size),
        through_origin=steady_level,
    )


def fit_split(tables: Sequence[RunTable]) -> SplitFit:
    """Brake balance and drive split of the training runs."""
    front, total = _totals(tables)
    brake = total < -TORQUE_MIN
    drive = total > TORQUE_MIN
    return SplitFit(
        brake=fit_share(front[brake], total[brake], "braking"),
        drive=fit_share(front[drive], total[drive], "drive"),
        rolling=fit_rolling(tables),
    )


def fit_rolling(tables: Sequence[RunTable]) -> RollingFit:
    """f_rr R from the left / right torque differences of each axle (module docstring)."""
    dts, dfzs = [], []
    for tb in tables:
        ok = scored_rows(tb)
        tq = tb.truth[ok, T.TORQUE : T.TORQUE + 4]
        fz = tb.truth[ok, T.FZ : T.FZ + 4]
        for left in (0, 2):
            dfz = fz[:, left] - fz[:, left + 1]
            use = np.abs(dfz) > DFZ_MIN
            dts.append(tq[use, left] - tq[use, left + 1])
            dfzs.append(dfz[use])
    dt = np.concatenate(dts) if dts else np.zeros(0)
    dfz = np.concatenate(dfzs) if dfzs else np.zeros(0)
    if dt.size < MIN_ROWS:
        return RollingFit(arm=0.0, rms=float("nan"), rows=int(dt.size))
    arm = float(np.clip(-(dt @ dfz) / (dfz @ dfz), 0.0, ARM_MAX))
    rms = float(np.sqrt(np.mean((dt + arm * dfz) ** 2)))
    return RollingFit(arm=arm, rms=rms, rows=int(dt.size))
