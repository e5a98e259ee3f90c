"""What the wheel speeds and the IMU show on straight, steady stretches: radii and offsets.

Symbols (per 10 ms row): w_k the ABS speed of wheel k (FL FR RL RR) [rad/s], R_k its
rolling radius [m], v_k = w_k R_k [m/s], delta = swa / steering_ratio the front road-wheel
angle [rad], V = (v_FL cos delta + v_FR cos delta + v_RL + v_RR) / 4 the car's speed [m/s]
(left and right cancel the yaw rate's share; ``dfree``: the derivative of the mean speed of
the axle the sheet says is not driven, free rolling unless braking; AWD: V), r_m, ax_m,
ay_m the gyro and accelerometers.

Straight and steady rows (``straight``): moving (V > ``V_MIN``), the steering centred
(|swa| < ``SWA_STRAIGHT``) and still (|d swa/dt| < ``SWA_RATE``), the gyro within
``R_BAND`` of its own median there, |dV/dt| < ``AX_STEADY``. On them the car goes straight
at a steady speed, so:

    yaw-rate offset  b_r = median(r_m)                       (standstill rows win: mean r_m)
    relative radii   R_k = R_0 / median(w_k / mean_j w_j)    (every wheel rolls the same way;
                     R_0: the sheet's radius, or scaled so that the mean wheel speed matches
                     the speed reference: R_0 = median(ref / mean_j (w_j R_j / R_0)))
    ay offset        b_y = median(ay_m - (r_m - b_r) V)       (no roll without lateral force)

The driven axle's slip under the cruising drive torque (rolling resistance and drag, a few
0.1 %) is read as a smaller radius: a bias of that size. The offsets are not keys of the
vehicle file (the ekf learns them while it runs); they correct the signals of the other fits
and are reported. ``smooth`` is the zero-phase moving average all fits apply alike to the
signals they compare (a derivative of the ABS speeds is too noisy otherwise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive.sheet import Sheet
from vecu.tools.identify.drive.source import CYCLE_S, DriveTable
from vecu.tools.identify.table import held

V_MIN = 3.0  # [m/s]
SWA_STRAIGHT = 0.03  # [rad] steering-wheel angle
SWA_RATE = 0.05  # [rad/s]
R_BAND = 0.01  # [rad/s]
AX_STEADY = 0.3  # [m/s^2]
SMOOTH = 9  # [cycles] moving-average length
MIN_ROWS = 100  # straight, steady rows needed (1 s)
MIN_STILL = 100  # standstill rows for the gyro offset from standstill


def smooth(x: np.ndarray, n: int = SMOOTH) -> np.ndarray:
    """Centred moving average of ``n`` samples (edges: the shorter window), gaps held."""
    x = held(x)
    k = np.ones(n) / n
    pad = n // 2
    xp = np.concatenate([np.full(pad, x[0]), x, np.full(pad, x[-1])]) if x.size else x
    return np.convolve(xp, k, mode="valid") if x.size else x


@dataclass
class Prepared:
    """One drive in the fits' terms (module docstring); arrays (n,) unless noted."""

    table: DriveTable
    ok: np.ndarray  # bool: every input finite and moving
    delta: np.ndarray  # [rad] front road-wheel angle
    v: np.ndarray  # [m/s] (n, 4) wheel speeds w_k R_k
    speed: np.ndarray  # [m/s] V
    dspeed: np.ndarray  # [m/s^2] dV/dt of the smoothed V
    dfree: np.ndarray  # [m/s^2] d/dt of the smoothed speed of the axle without drive
    ax: np.ndarray  # [m/s^2] smoothed ax_m
    ay: np.ndarray  # [m/s^2] smoothed ay_m
    r: np.ndarray  # [rad/s] smoothed r_m minus the offset (once known)
    still: np.ndarray  # bool: standstill (every wheel speed 0)


def prepare(tb: DriveTable, sheet: Sheet, radii: Sequence[float], r_offset: float) -> Prepared:
    """The derived signals of one drive with radii ``radii`` [m] and gyro offset [rad/s]."""
    fin = tb.complete()
    delta = held(tb.swa) / sheet.steering_ratio
    v = held_cols(tb.w) * np.asarray(radii)
    c = np.cos(delta)
    speed = (v[:, 0] * c + v[:, 1] * c + v[:, 2] + v[:, 3]) / 4.0
    sv = smooth(speed)
    dv = np.gradient(sv, CYCLE_S) if sv.size > 1 else np.zeros_like(sv)
    still = fin & np.all(held_cols(tb.w) == 0.0, axis=1)
    free = {"FWD": (v[:, 2] + v[:, 3]) / 2.0, "RWD": (v[:, 0] + v[:, 1]) * c / 2.0}
    fs = smooth(free.get(sheet.drive, speed))
    df = np.gradient(fs, CYCLE_S) if fs.size > 1 else np.zeros_like(fs)
    return Prepared(
        table=tb,
        ok=fin & (speed > V_MIN),
        delta=delta,
        v=v,
        speed=speed,
        dspeed=dv,
        dfree=df,
        ax=smooth(tb.ax),
        ay=smooth(tb.ay),
        r=smooth(tb.r) - r_offset,
        still=still,
    )


def held_cols(x: np.ndarray) -> np.ndarray:
    """``held`` per column of an (n, k) array."""
    return np.column_stack([held(x[:, j]) for j in range(x.shape[1])])


def straight(p: Prepared) -> np.ndarray:
    """Straight, steady rows (module docstring)."""
    swa = held(p.table.swa)
    rate = np.gradient(smooth(swa), CYCLE_S) if swa.size > 1 else np.zeros_like(swa)
    rows = p.ok & (np.abs(swa) < SWA_STRAIGHT) & (np.abs(rate) < SWA_RATE)
    rows &= np.abs(p.dspeed) < AX_STEADY
    if rows.sum() > 0:
        rows &= np.abs(p.r - np.median(p.r[rows])) < R_BAND
    return rows


@dataclass(frozen=True)
class StraightFit:
    """Radii and offsets (module docstring); ``rows``: straight steady rows used."""

    radii: tuple[float, float, float, float]  # [m]
    radius_scale_from: str  # "speed reference" or the sheet's source
    r_offset: float  # [rad/s]
    r_offset_from: str  # "standstill" or "straight driving"
    ay_offset: float | None  # [m/s^2]
    rows: int
    still_rows: int
    ratio_spread: float  # [-] robust spread (MAD) of the wheel ratios on those rows
    reference_ratio: float | None  # [-] reference / wheel speed before the scaling


def fit_straight(tables: Sequence[DriveTable], sheet: Sheet) -> StraightFit:
    """Radii and offsets from the straight, steady rows of every drive."""
    r0 = sheet.rolling_radius
    preps = [prepare(tb, sheet, (r0,) * 4, 0.0) for tb in tables]
    rows = [straight(p) for p in preps]
    n = int(sum(int(m.sum()) for m in rows))
    still = np.concatenate([p.table.r[p.still] for p in preps])
    r_off, off_from = 0.0, "none (no straight stretch)"
    if still.size >= MIN_STILL:
        r_off, off_from = float(np.mean(still)), "standstill"
    elif n:
        r_off = float(np.median(np.concatenate([p.r[m] for p, m in zip(preps, rows, strict=True)])))
        off_from = "straight driving"
    if n < MIN_ROWS:
        return StraightFit(
            (r0,) * 4,
            sheet.radius_from,
            r_off,
            off_from,
            None,
            n,
            int(still.size),
            float("nan"),
            None,
        )
    w = np.concatenate([held_cols(p.table.w)[m] for p, m in zip(preps, rows, strict=True)])
    ratio = w / w.mean(axis=1, keepdims=True)
    med = np.median(ratio, axis=0)
    spread = float(np.median(np.abs(ratio - med)))
    rel = 1.0 / med
    rel /= rel.mean()
    radii = r0 * rel
    scale_from = sheet.radius_from
    ref_ratio = None
    refs = [(p, m) for p, m in zip(preps, rows, strict=True) if p.table.ref is not None]
    if refs:
        x = np.concatenate([(held_cols(p.table.w)[m] * radii).mean(axis=1) for p, m in refs])
        y = np.concatenate([p.table.ref[m] for p, m in refs])
        good = np.isfinite(y) & (y > V_MIN)
        if good.sum() >= MIN_ROWS:
            ref_ratio = float(np.median(y[good] / x[good]))
            radii = radii * ref_ratio
            scale_from = "speed reference"
    preps = [prepare(tb, sheet, radii, r_off) for tb in tables]
    ay_res = np.concatenate([(p.ay - p.r * p.speed)[m] for p, m in zip(preps, rows, strict=True)])
    return StraightFit(
        radii=tuple(float(x) for x in radii),  # type: ignore[arg-type]
        radius_scale_from=scale_from,
        r_offset=r_off,
        r_offset_from=off_from,
        ay_offset=float(np.median(ay_res)),
        rows=n,
        still_rows=int(still.size),
        ratio_spread=spread,
        reference_ratio=ref_ratio,
    )
