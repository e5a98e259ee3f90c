"""Fits of two sensor properties the ekf mode needs: the ABS age and the IMU's gravity.

ABS age (``abs_age`` [s]): the ECU takes an ABS wheel speed as the speed ``abs_age`` before
its frame's instant and predicts it forward with the measured acceleration,
    w_true = w_abs + age ax_m / R_r                 (``ecu.observer.ekf`` wheel update)
(a toothed wheel's speed is an average over its last tooth periods: it lags). Method: least
squares of w_true - w_abs on ax_m / R_r, with one intercept per wheel (a tooth-pitch bias),
over the rows with every value finite and the car above ``MIN_SPEED``; clipped to [0, 0.1].

IMU gravity (``imu_gravity``): an accelerometer fixed to the body reads the gravity of its
roll and pitch, ay_m = ay + g sin(roll) + b_y and ax_m = ax - g sin(pitch) + b_x.
Method: least squares of the measured minus the truth accelerations on g sin(roll) and
-g sin(pitch) (one gain k for both, intercepts b_x, b_y); the IMU reads gravity when
k > 0.5 (a perfectly levelled or compensated IMU gives k = 0, a body-fixed one k = 1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.plant import truth as T
from vecu.tools.identify.loads import scored_rows
from vecu.tools.identify.table import M_AX, M_AY, M_WS, RunTable

MIN_SPEED = 3.0  # [m/s]
MIN_ROWS = 50
AGE_RANGE = (0.0, 0.1)  # [s] the schema's range of abs_age
GRAVITY_GAIN = 0.5  # [-] threshold on k


@dataclass(frozen=True)
class SensorFit:
    abs_age: float | None  # [s] (None: too few rows)
    abs_age_rows: int
    gravity_gain: float | None  # [-] k (None: too few rows or no roll/pitch)
    imu_gravity: bool | None


def _rows(tb: RunTable) -> np.ndarray:
    ok = scored_rows(tb) & np.all(np.isfinite(tb.meas[:, : M_AY + 1]), axis=1)
    return ok & (tb.truth[:, T.VX] > MIN_SPEED)


def fit_abs_age(tables: Sequence[RunTable], base: VehicleParams) -> tuple[float | None, int]:
    """(age [s], rows) of the ABS wheel speeds (module docstring)."""
    xs, ys, wheel = [], [], []
    radius = np.asarray(base.rolling_radius)
    for tb in tables:
        ok = _rows(tb)
        for k in range(4):
            xs.append(tb.meas[ok, M_AX] / radius[k])
            ys.append(tb.truth[ok, T.OMEGA + k] - tb.meas[ok, M_WS + k])
            wheel.append(np.full(int(ok.sum()), k))
    if not xs:
        return None, 0
    x, y, wk = np.concatenate(xs), np.concatenate(ys), np.concatenate(wheel)
    if x.size < 4 * MIN_ROWS or float(np.std(x)) == 0.0:
        return None, int(x.size) // 4
    a = np.column_stack([x, *(wk == k for k in range(4))]).astype(np.float64)
    sol, *_ = np.linalg.lstsq(a, y, rcond=None)
    return float(np.clip(sol[0], *AGE_RANGE)), int(x.size) // 4


def fit_gravity(tables: Sequence[RunTable], g: float) -> float | None:
    """The gain k of the gravity of roll and pitch in the accelerometers (module docstring)."""
    rows_x, rows_y = [], []
    for tb in tables:
        ok = _rows(tb)
        tr, m = tb.truth[ok], tb.meas[ok]
        rows_y.append((g * np.sin(tr[:, T.ROLL]), m[:, M_AY] - tr[:, T.AY]))
        rows_x.append((-g * np.sin(tr[:, T.PITCH]), m[:, M_AX] - tr[:, T.AX]))
    if not rows_y:
        return None
    gy, ey = (np.concatenate(v) for v in zip(*rows_y, strict=True))
    gx, ex = (np.concatenate(v) for v in zip(*rows_x, strict=True))
    n = gy.size
    if n < MIN_ROWS or float(np.sqrt(np.mean(gy**2) + np.mean(gx**2))) < 1e-3:
        return None
    a = np.zeros((2 * n, 3))
    a[:n, 0], a[:n, 1] = gy, 1.0
    a[n:, 0], a[n:, 2] = gx, 1.0
    sol, *_ = np.linalg.lstsq(a, np.concatenate([ey, ex]), rcond=None)
    return float(sol[0])


def fit_sensors(tables: Sequence[RunTable], base: VehicleParams) -> SensorFit:
    """ABS age and IMU gravity of the training runs."""
    age, n = fit_abs_age(tables, base)
    k = fit_gravity(tables, base.gravity)
    return SensorFit(
        abs_age=age,
        abs_age_rows=n,
        gravity_gain=k,
        imu_gravity=None if k is None else bool(k > GRAVITY_GAIN),
    )
