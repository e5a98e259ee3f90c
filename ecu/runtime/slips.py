"""The slip each wheel should show for the measured ax: the wheels' checks' expectation.

Used by ``integrity.check_wheels`` (the axles' consistency and the front/rear check) and the
sensors' cross-checks. Each axle takes its share of M ax (the vehicle file's brake balance or
drive split, else 0.6 front braking and 0.5 driving), split equally left and right, at the
wheel's quasi-static load Fz (eq. 16). A wheel's slip is where the vehicle file's tire curve
(``[estimator.tire]``, pure longitudinal slip: ``ekf_model.tire_forces``) gives that Fx,
    Fx / Fz = D sin(C atan(B s - E (B s - atan(B s)))),  D = peak_x (1 + load_peak_x dFz),
    B = stiffness_x / (C D),
inverted on its rising branch (Newton on B s); without an ``[estimator]`` section it is
Fx / (stiffness Fz), the small-slip limit, with the paper's tire coefficients. The curve
matters where a wheel works hard: measured, accelerating in a turn (vehicle 1, front drive,
fault-free), the inner front wheel's slip grew faster than the linear law says and its
left/right residual reached 104 % of the limit (a false WS_FAULT_FL).

The loads take the accelerometers as a body-fixed IMU reads them, tilt's gravity included
(the wheel loads' height, ``P_H``, is identified on such readings): a levelled IMU's
(``imu_gravity = false``) ax and ay are scaled up by the quasi-static tilt, 1 + g k. Without
that, the same acceleration in a turn with a levelled IMU named the FL wheel for 2.6 s (the
inner front wheel's expected slip came out too small, its mild-driving residual 0.0085
against the 0.0045 limit; 0.0015 now, -0.0012 with a body-fixed IMU).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import (
    P_K_BBAL,
    P_K_DSPLIT,
    P_K_GRAV,
    P_K_PRESENT,
    P_KS_PITCH_GRAD,
    P_KS_ROLL_GRAD,
    P_KT_CURV_X,
    P_KT_LOAD_PEAK_X,
    P_KT_NOMINAL_LOAD,
    P_KT_PEAK_X,
    P_KT_SHAPE_X,
    P_KT_STIFF_X,
)
from vecu.ecu.observer.model import wheel_load
from vecu.ecu.observer.params import P_C1, P_C2, P_C3, P_G, P_H, P_LF, P_LR, P_M


@kernel
def slip_stiffness(p, k: int) -> float:
    """Longitudinal slip stiffness per unit load [1/unit slip] of the vehicle's tire model."""
    if p[P_K_PRESENT] == 1.0:
        return p[P_KT_STIFF_X]
    return p[P_C1 + k] * p[P_C2 + k] - p[P_C3 + k]


USE_MAX = 0.95  # [-] share of the curve's peak beyond which the slip is taken at it (near the
# peak the curve is flat: any slip from there to the peak gives about the same force)
PEAK_RELEASE = 0.80  # [-] a hold begun beyond USE_MAX lasts until every wheel's share is below
# this: a braked wheel that went past its peak stays in the curve's flat top, or beyond it,
# while the demand is near the peak (measured: a fault-free 0.86 g stop, vehicle 2, a heavier
# car than the ECU's calibration: the rear wheels' share went 0.98 -> 0.87-0.94 after the hold,
# their slips 8 % against the fronts' 4 %, RL and RR 1.8 % apart; the axle's residual reached
# 0.0247 against the 0.02 limit, and ax, which "explained" it, was named for 1.1-2.1 s)
NEWTON_STEPS = 6  # on B s (the curvature's term is monotone for E <= 1: converged to 1e-12)
CURV_MAX = 0.99  # [-] E above: taken as this (a curve with E > 1 is not monotone)


@kernel
def peak_force(p, fz: float) -> float:
    """[N] the vehicle file's longitudinal friction peak at load ``fz`` [N] (``tire_forces``'
    D times the load)."""
    fzn = p[P_KT_NOMINAL_LOAD]
    d = p[P_KT_PEAK_X] * (1.0 + p[P_KT_LOAD_PEAK_X] * (fz - fzn) / fzn)
    return fz * (d if d > 0.05 else 0.05)  # (the floor as ``tire_forces``)


@kernel
def slip_of_force(p, fx: float, fz: float) -> float:
    """Longitudinal slip [-] at which the vehicle file's tire curve gives ``fx`` [N] at load
    ``fz`` [N] > 0 (module docstring)."""
    return slip_under_peak(p, fx, fz, peak_force(p, fz))


@kernel
def slip_under_peak(p, fx: float, fz: float, peak: float) -> float:
    """``slip_of_force`` with the load's peak [N] (``peak_force``) already known."""
    d = peak / fz
    c = p[P_KT_SHAPE_X]
    e = min(p[P_KT_CURV_X], CURV_MAX)
    b = p[P_KT_STIFF_X] / (c * d)
    f = max(-USE_MAX, min(USE_MAX, fx / (fz * d)))
    phi = math.asin(f) / c  # C atan(...) on the rising branch
    phi = max(-1.5, min(1.5, phi))  # (a shape C < 1 would reach pi / 2 before the peak)
    y = math.tan(phi)
    z = y  # B s: (1 - E) z + E atan(z) = y
    for _ in range(NEWTON_STEPS):
        z -= ((1.0 - e) * z + e * math.atan(z) - y) / ((1.0 - e) + e / (1.0 + z * z))
    return z / b


@kernel
def expected_slips(u, p, out) -> tuple[float, float]:
    """Slip of each wheel if the axle's share of M ax is split equally left and right.

    Returns the smallest wheel load as a share of its static load (quasi-static, eq. 16), and
    the largest share of a wheel's tire peak that its share of M ax asks for (0 without an
    ``[estimator]``): beyond USE_MAX the slip is not set by the force (ABS, a locking or
    spinning wheel), and ``integrity`` holds the checks that rest on the expected slips until
    every wheel is below PEAK_RELEASE, as for a lifting wheel (measured: a fault-free 0.9 g
    stop, vehicle 1, the rear wheels at the cap, RR named INCONSISTENT for 0.95 s and ax out
    after it).
    """
    ax, ay = u[ob.AX], u[ob.AY]
    if p[P_K_PRESENT] == 1.0 and p[P_K_GRAV] == 0.0:
        # a levelled IMU: read as a body-fixed one would in the quasi-static state (the
        # tilt's gravity added, ay_m = ay (1 + g k_r), ax_m = ax (1 + g k_p)), which is what
        # the wheel loads' height was identified on
        ax *= 1.0 + p[P_G] * p[P_KS_PITCH_GRAD]
        ay *= 1.0 + p[P_G] * p[P_KS_ROLL_GRAD]
    if p[P_K_PRESENT] == 1.0:
        front = p[P_K_BBAL] if ax < 0.0 else p[P_K_DSPLIT]
    else:
        front = 0.6 if ax < 0.0 else 0.5
    share_f = p[P_LR] / (p[P_LF] + p[P_LR])
    least = 1.0
    use = 0.0
    for k in range(4):
        share = front if k < 2 else 1.0 - front
        fx = 0.5 * share * p[P_M] * ax
        fz = wheel_load(p, k, ax, ay, share_f, p[P_H])
        fz0 = wheel_load(p, k, 0.0, 0.0, share_f, p[P_H])
        least = min(least, fz / fz0)
        if p[P_K_PRESENT] == 1.0:
            out[k] = 0.0
            if fz > 1.0:
                peak = peak_force(p, fz)
                out[k] = slip_under_peak(p, fx, fz, peak)
                use = max(use, abs(fx) / peak)
        else:
            stiff = slip_stiffness(p, k) * fz
            out[k] = fx / stiff if stiff > 1.0 else 0.0
    return least, use
