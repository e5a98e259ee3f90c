"""Roll and pitch from the IMU against the wheel-speed kinematics, and the ABS frames' age.

An accelerometer fixed to the body reads the gravity of its roll phi and pitch theta
(``tools.identify.sensors``), and the ekf's suspension model (``tools.identify.suspension``)
makes them second-order filters F of the kinematic accelerations:

    ax_m = ax + g k_p F(ax; w_p, zeta_p) + b_x        (pitch -theta = k_p F(ax), nose down)
    ay_m = ay + g k_r F(ay; w_r, zeta_r) + b_y        (roll phi = k_r F(ay))

ax, ay the kinematic accelerations of the CG [m/s^2], g [m/s^2], k [rad per m/s^2], w
[rad/s], zeta [-], b the offsets [m/s^2]. Without truth the kinematics come from the wheels:

    ax = dV/dt at t + age   V the mean speed of the axle without drive (``kinematics``:
                            ``dfree``) on the rows without braking (ax_m > ``NO_BRAKE``,
                            ``SETTLE`` after the last braking row), where it rolls
                            free: a braked or driven wheel's slip builds up and decays
                            with the torque, and its dV/dt is metres per second
                            squared off for 0.1-0.3 s; the ABS speed of a frame is the
                            speed ``age`` [s] before its instant (abs_age)
    ay = r V + dVy/dt       r the gyro minus its offset; dVy/dt from the lateral model
                            (``lateral``; 0 when it could not be fitted: steady corners only)

Method: for pitch and the age together a grid over (age, w_p, zeta_p) (``AGE_GRID``,
``W_GRID``, ``Z_GRID``; the ECU's discrete filter, ``tools.identify.filters``), at each node
least squares of ax_m - ax on [F(ax), 1]; the smallest RMS residual wins, then a finer grid
around it. Roll: the same grid over (w_r, zeta_r) at the fitted age. The same moving average
(``kinematics.smooth``) is on both sides. The uncertainty of a gradient is its least-squares
standard error inflated by the residual's correlation time (``EFFECTIVE``).

Whether the IMU reads gravity (``imu_gravity``): a body-fixed IMU shows g k > 0 with k in
the passenger-car range; a fitted k below ``K_MIN`` on both axes is a levelled or
compensated IMU (or a body that does not roll: the two cannot be told apart), and the
gradients then come from the prior (``PRIOR``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive.kinematics import Prepared
from vecu.tools.identify.drive.sheet import G
from vecu.tools.identify.drive.source import CYCLE_S
from vecu.tools.identify.filters import filtered

AGE_GRID = np.arange(0.0, 0.0301, 0.002)  # [s]
W_GRID = np.arange(4.0, 30.01, 2.0)  # [rad/s]
Z_GRID = np.arange(0.1, 1.01, 0.1)  # [-]
WARMUP = 50  # [cycles] not scored at the start of a drive (the filter starts at rest)
K_MAX = 0.03  # [rad per m/s^2] a soft car's roll gradient (1.7 deg per m/s^2) at most
K_MIN = 0.002  # [rad per m/s^2] below on both axes: the IMU does not read gravity
NO_BRAKE = -0.2  # [m/s^2] rows of the pitch and age fit: ax_m above
SETTLE = 30  # [cycles] and this long after the last braking row
RESOLVED = 0.02  # [-] the drive's dynamics must fit the residual this much better than the prior's
MIN_STD = 0.5  # [m/s^2] RMS acceleration needed on the axis
EFFECTIVE = 20  # [cycles] correlation time of the residual (uncertainty of a gradient)
# prior: (frequency [rad/s], damping [-], gradient [rad per m/s^2]) of a passenger car
PRIOR = {"roll": (12.0, 0.5, 0.008), "pitch": (10.0, 0.4, 0.004)}


@dataclass(frozen=True)
class AxisFit:
    """One axis: the filter, its gradient and where it came from."""

    frequency: float  # [rad/s]
    damping: float  # [-]
    gradient: float  # [rad per m/s^2]
    gradient_sigma: float  # [rad per m/s^2]
    offset: float  # [m/s^2] b of the axis
    rms: float  # [m/s^2] residual
    rows: int
    source: str  # "drive" or "prior"
    note: str = ""


@dataclass(frozen=True)
class TiltFit:
    pitch: AxisFit
    roll: AxisFit
    abs_age: float | None  # [s]
    abs_age_sigma: float  # [s] the grid step, or the spread of the nearby minimum
    imu_gravity: bool
    gravity_note: str


def _shift(p: Prepared, age: float) -> np.ndarray:
    """d(free axle speed)/dt at t + age (linear interpolation, held at the ends)."""
    t = np.arange(p.dfree.size) * CYCLE_S
    return np.interp(t + age, t, p.dfree)


def _node(us, ys, masks, w: float, z: float) -> tuple[float, float, float, float]:
    """(rms, gain, intercept, sigma of gain) of y = gain F(u) + b at one filter node."""
    fx = np.concatenate([filtered(u, w, z)[m] for u, m in zip(us, masks, strict=True)])
    y = np.concatenate([yy[m] for yy, m in zip(ys, masks, strict=True)])
    a = np.column_stack([fx, np.ones_like(fx)])
    sol, *_ = np.linalg.lstsq(a, y, rcond=None)
    e = y - a @ sol
    rms = float(np.sqrt(np.mean(e**2)))
    var = np.linalg.pinv(a.T @ a)[0, 0] * rms**2 * EFFECTIVE
    return rms, float(sol[0]), float(sol[1]), float(np.sqrt(max(var, 0.0)))


def _grid(us, ys, masks) -> tuple[float, float, tuple[float, float, float, float], bool]:
    """(w, zeta, node result, at the grid's edge) of the best node, coarse then fine."""
    best = None
    for w in W_GRID:
        for z in Z_GRID:
            res = _node(us, ys, masks, float(w), float(z))
            if best is None or res[0] < best[2][0]:
                best = (float(w), float(z), res)
    assert best is not None
    edge = best[0] in (W_GRID[0], W_GRID[-1]) or best[1] in (Z_GRID[0], Z_GRID[-1])
    w0, z0 = best[0], best[1]
    for w in np.linspace(w0 - 2.0, w0 + 2.0, 9):
        for z in np.linspace(z0 - 0.1, z0 + 0.1, 9):
            if w <= 0.5 or z <= 0.01:
                continue
            res = _node(us, ys, masks, float(w), float(z))
            if res[0] < best[2][0]:
                best = (float(w), float(z), res)
    return best[0], best[1], best[2], edge


def _masks(preps: Sequence[Prepared]) -> list[np.ndarray]:
    out = []
    for p in preps:
        m = p.ok.copy()
        m[:WARMUP] = False
        out.append(m)
    return out


def _prior(axis: str, note: str) -> AxisFit:
    w, z, k = PRIOR[axis]
    return AxisFit(w, z, k, k, 0.0, float("nan"), 0, "prior", note)


def _rolling_free(p: Prepared) -> np.ndarray:
    """Rows without braking (ax_m > ``NO_BRAKE``) and at least ``SETTLE`` after one: a
    released wheel's slip decays over 0.1-0.3 s (from a firm braking's 3-5 % on the front
    axle that is 0.5-1 m/s of speed), and its dV/dt meanwhile is not the car's."""
    braking = p.ax <= NO_BRAKE
    recent = np.convolve(braking.astype(float), np.ones(SETTLE + 1), mode="full")[: braking.size]
    return ~braking & (recent == 0.0)


def fit_pitch_age(preps: Sequence[Prepared]) -> tuple[AxisFit, float | None, float]:
    """(pitch axis, abs_age [s] or None, its uncertainty [s])."""
    masks = [m & _rolling_free(p) for m, p in zip(_masks(preps), preps, strict=True)]
    n = int(sum(int(m.sum()) for m in masks))
    axs = np.concatenate([p.dfree[m] for p, m in zip(preps, masks, strict=True)]) if n else []
    if n < 200 or float(np.std(axs)) < MIN_STD:
        return _prior("pitch", "the drive holds too little braking and accelerating"), None, 0.0
    by_age = []
    for age in AGE_GRID:
        us = [_shift(p, float(age)) for p in preps]
        ys = [p.ax - u for p, u in zip(preps, us, strict=True)]
        coarse = min(
            (
                (*_node(us, ys, masks, float(w), float(z)), float(w), float(z))
                for w in W_GRID[::2]
                for z in Z_GRID[::2]
            ),
            key=lambda r: r[0],
        )
        by_age.append(coarse[0])
    errs = np.array(by_age)
    i = int(np.argmin(errs))
    age = float(AGE_GRID[i])
    near = AGE_GRID[errs < errs[i] * 1.01]  # ages within 1 % of the best residual
    age_sigma = max(float(near.max() - near.min()) / 2.0, float(AGE_GRID[1] - AGE_GRID[0]))
    us = [_shift(p, age) for p in preps]
    ys = [p.ax - u for p, u in zip(preps, us, strict=True)]
    return _axis("pitch", us, ys, masks, n, 0.0), age, age_sigma


def fit_roll(
    preps: Sequence[Prepared], dvy: Sequence[np.ndarray] | None, ay_offset: float
) -> AxisFit:
    """The roll axis (module docstring); ``dvy`` per drive [m/s^2] or None."""
    masks = _masks(preps)
    us = []
    for j, p in enumerate(preps):
        u = p.r * p.speed + (0.0 if dvy is None else dvy[j])
        us.append(u)
    n = int(sum(int(m.sum()) for m in masks))
    ays = np.concatenate([u[m] for u, m in zip(us, masks, strict=True)]) if n else []
    if n < 200 or float(np.std(ays)) < MIN_STD:
        return _prior("roll", "the drive holds too little cornering")
    ys = [p.ay - ay_offset - u for p, u in zip(preps, us, strict=True)]
    return _axis("roll", us, ys, masks, n, ay_offset)


def _axis(axis: str, us, ys, masks, n: int, offset: float) -> AxisFit:
    """The grid fit of one axis; an optimum on the grid's edge (the dynamics not seen in the
    drive), or one that fits the residual less than ``RESOLVED`` better than the prior's
    frequency and damping (a flat optimum: a firm braking's pitch found 5 rad/s and 0.7 on
    vehicle 2 where the truth is 9.1 and 0.32, 0.2 % better than the prior's 10 and 0.4),
    keeps the prior's and fits the gradient alone."""
    w, z, (rms, gain, b, sg), edge = _grid(us, ys, masks)
    if gain / G > K_MAX:  # no passenger car tilts that far: the fit read something else
        why = (
            f"fitted {axis} gradient {gain / G:.4f} rad per m/s^2 beyond a car's {K_MAX} "
            "(road grade or speed changes the drive could not separate): from the prior"
        )
        return _prior(axis, why)
    note = ""
    wp, zp, _k = PRIOR[axis]
    at_prior = _node(us, ys, masks, wp, zp)
    if edge:
        note = "its dynamics not seen in the drive (optimum on the grid's edge): from the prior"
    elif at_prior[0] < rms * (1.0 + RESOLVED):
        note = (
            "its dynamics not resolved by the drive (the prior's fit the residual within "
            f"{at_prior[0] / rms - 1.0:.1%} of the best node's {w:g} rad/s, {z:.2f}): "
            "from the prior"
        )
    if note:
        w, z = wp, zp
        rms, gain, b, sg = at_prior
    return AxisFit(w, z, gain / G, sg / G, b + offset, rms, n, "drive", note)


def fit_tilt(
    preps: Sequence[Prepared], dvy: Sequence[np.ndarray] | None, ay_offset: float
) -> TiltFit:
    """Pitch, age, roll and the IMU's gravity (module docstring)."""
    pitch, age, age_sigma = fit_pitch_age(preps)
    roll = fit_roll(preps, dvy, ay_offset)
    fitted = [a for a in (pitch, roll) if a.source == "drive"]
    if not fitted:
        return TiltFit(
            pitch, roll, age, age_sigma, True, "not seen (no excitation): assumed body-fixed"
        )
    ks = ", ".join(f"{(a is pitch and 'pitch') or 'roll'} {a.gradient:.4f}" for a in fitted)
    if all(a.gradient < K_MIN for a in fitted):
        note = (
            f"fitted gravity gradients {ks} rad per m/s^2 below {K_MIN}: a levelled or "
            "compensated IMU; gradients from the prior"
        )
        return TiltFit(_prior("pitch", note), _prior("roll", note), age, age_sigma, False, note)
    return TiltFit(
        pitch,
        roll,
        age,
        age_sigma,
        True,
        f"the accelerometers read the body's tilt (gradients {ks} rad per m/s^2)",
    )
