"""The axles against each other: front/rear consistency of the wheel speeds (every mode).

Part of the integrity monitor (``ecu.runtime.integrity.check_wheels``, whose docstring states
the check): the two axles' speeds at the CG,
    a_f = [(v_FL + v_FR) / 2] / cos d - r L_f tan d,   a_r = (v_RL + v_RR) / 2,
    v_k = w_k R_k / (1 + s_k)  (s_k: the expected slips of the axles' shares of M ax),
where an axle has a wheel the left/right check flagged, from its other wheel carried over half
the track. In mild driving, (a_f - a_r) / v low-passed (G_FR_TAU) beyond G_FR_LIMIT means an
axle is off as a whole (both its wheels mis-scaled: a wrong tire size on one axle); the axle
that moved away from a speed reference (ax integrated, pulled to the wheels over G_FR_REF_TAU)
is the one, when it moved at least twice as far as the other. A fast stage beside it (FR_FAST_TAU
against FR_FAST_FACTOR x the limit, after FR_FAST_AFTER of mild driving, while no axle's own
wheels disagree: one stepped wheel is the left/right check's) names a step of an axle's scale
within a few cycles, and in its own cycle when that cycle's disagreement alone is beyond
FR_RAW_FACTOR x the limit, before the filter takes it. Float states in ``x[X_INTEG + I_*]``
(``integrity_slots``: I_FR.. I_VREF_SET, I_FR_FAST.. I_MILD_T); the axle flags in C_AXLE_FLAG,
XF_AXLES where it cannot tell.
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_EF, P_ER, P_LF, P_RR
from vecu.ecu.runtime.crosscheck import XF_AXLES
from vecu.ecu.runtime.integrity_slots import (
    I_AXDEV,
    I_AXDEV_FAST,
    I_FR,
    I_FR_FAST,
    I_MILD_T,
    I_VREF,
    I_VREF_SET,
)
from vecu.ecu.runtime.residual import DT, lowpass
from vecu.ecu.runtime.slots import (
    C_AXLE_FLAG,
    C_INCONSISTENT,
    C_INCONSISTENT_CYCLES,
    C_XFLAGS,
    G_CONS_VMIN,
    G_FR_LIMIT,
    G_FR_REF_TAU,
    G_FR_TAU,
)

FR_FAST_TAU = 0.03  # [s] the fast stage: a step of an axle's scale is out within a few cycles
FR_FAST_FACTOR = 2.5  # [-] ... judged against this many times G_FR_LIMIT (measured fault-free,
# every shipped scenario x vehicles 1 and 2, realistic sensors: |fast| at most 0.85 of it). The
# slow stage alone took 0.14 s to name a 3 % step of the rear axle while the ekf followed it
# (Vx 0.23 m/s, torques 290 N m off, sent VALID)
FR_RAW_FACTOR = 3.0  # [-] a cycle's own disagreement beyond this many times G_FR_LIMIT (in
# the same mild driving) seeds the fast stage: a step of an axle is out in its own cycle,
# before the ekf takes it (measured fault-free: at most 1.12 of G_FR_LIMIT; the ekf took a 3 %
# step of the rear axle into the torques at once, 290 N m sent VALID for that cycle)
FR_LR_QUIET = 0.02  # [-] an axle's own left/right disagreement this cycle beyond (G_CONS_LIMIT):
# one wheel stepped, the left/right check's to name; the fast stage does not judge the axles
FR_FAST_AFTER = 0.2  # [s] of mild driving in a row before the fast stage judges: the slips'
# model lags a pedal change (measured: full throttle to a brake, the drive slip of 3.5 % read
# 2.8 % of front/rear disagreement while ax crossed the mild band)


@kernel
def ground_speed(u, p, slips, k: int) -> float:
    return u[ob.OMEGA + k] * p[P_RR + k] / (1.0 + slips[k])


@kernel
def axle_speed(u, p, c, slips, kl: int, r: float) -> float:
    """Mean wheel-frame speed of an axle's wheels (their CG-side mean), from the wheel the
    left/right check did not flag where it flagged one (carried over half the track)."""
    e = p[P_EF] if kl == 0 else p[P_ER]
    cd = math.cos(u[ob.DELTA + kl])
    vl = ground_speed(u, p, slips, kl)
    vr = ground_speed(u, p, slips, kl + 1)
    if c[C_INCONSISTENT + kl] > 0:
        return vr - e * r * cd
    if c[C_INCONSISTENT + kl + 1] > 0:
        return vl + e * r * cd
    return 0.5 * (vl + vr)


@kernel
def _left_right_quiet(u, p, c, slips, r: float, v: float) -> bool:
    """No axle whose wheels (neither flagged) disagree beyond FR_LR_QUIET this cycle."""
    for kl in (0, 2):
        if c[C_INCONSISTENT + kl] + c[C_INCONSISTENT + kl + 1] > 0:
            continue
        e = p[P_EF] if kl == 0 else p[P_ER]
        cd = math.cos(u[ob.DELTA + kl])
        d = ground_speed(u, p, slips, kl) - ground_speed(u, p, slips, kl + 1) + 2.0 * e * r * cd
        if abs(d) > FR_LR_QUIET * abs(v):
            return False
    return True


@kernel
def front_rear(u, x, p, c, cfg, slips, v: float, mild: bool) -> int:
    """The two axles' speeds at the CG, in mild driving: an axle that is off as a whole (both
    its wheels mis-scaled) is flagged (C_AXLE_FLAG) when a speed reference (ax integrated,
    G_FR_REF_TAU) tells which; else XF_AXLES (returned) flags both, none taken out."""
    g = ob.X_INTEG
    r = u[ob.YAW_RATE]
    cd = math.cos(u[ob.DELTA])
    sd = math.sin(u[ob.DELTA])
    a_f = axle_speed(u, p, c, slips, 0, r) / cd - r * p[P_LF] * sd / cd
    a_r = axle_speed(u, p, c, slips, 2, r)
    if x[g + I_VREF_SET] == 0.0:
        x[g + I_VREF] = 0.5 * (a_f + a_r)
        x[g + I_VREF_SET] = 1.0
    # the reference: ax integrated, pulled slowly to the axles not flagged
    ok_f = c[C_AXLE_FLAG] == 0
    ok_r = c[C_AXLE_FLAG + 1] == 0
    target = 0.5 * (a_f + a_r)
    if ok_f and not ok_r:
        target = a_f
    elif ok_r and not ok_f:
        target = a_r
    x[g + I_VREF] += DT * u[ob.AX] + DT / cfg[G_FR_REF_TAU] * (target - x[g + I_VREF])
    flags = 0
    if abs(v) < cfg[G_CONS_VMIN]:
        return c[C_XFLAGS] & XF_AXLES
    a = DT / cfg[G_FR_TAU]
    af = DT / FR_FAST_TAU
    x[g + I_MILD_T] = x[g + I_MILD_T] + DT if mild else 0.0
    judged = x[g + I_MILD_T] >= FR_FAST_AFTER and _left_right_quiet(u, p, c, slips, r, v)
    if mild:
        d_fr, dev_f, dev_r = (a_f - a_r) / v, (a_f - x[g + I_VREF]) / v, (a_r - x[g + I_VREF]) / v
        lowpass(x, g + I_FR, d_fr, a)
        lowpass(x, g + I_AXDEV, dev_f, a)
        lowpass(x, g + I_AXDEV + 1, dev_r, a)
        if not judged:  # from zero when judged again: what one wheel's step (the left/right
            # check's to name) put in it must not stay
            af, d_fr, dev_f, dev_r = 1.0, 0.0, 0.0, 0.0
        elif abs(d_fr) > FR_RAW_FACTOR * cfg[G_FR_LIMIT]:
            af = 1.0  # a step of an axle: judged on this cycle's own disagreement
        lowpass(x, g + I_FR_FAST, d_fr, af)
        lowpass(x, g + I_AXDEV_FAST, dev_f, af)
        lowpass(x, g + I_AXDEV_FAST + 1, dev_r, af)
    lim = cfg[G_FR_LIMIT]
    d = abs(x[g + I_FR])
    fast = judged and abs(x[g + I_FR_FAST]) > FR_FAST_FACTOR * lim
    was = c[C_AXLE_FLAG] + c[C_AXLE_FLAG + 1] > 0 or (c[C_XFLAGS] & XF_AXLES) != 0
    if d > lim or fast or (was and (d > 0.5 * lim or not mild)):
        if not was or (c[C_XFLAGS] & XF_AXLES) != 0:
            i_dev = I_AXDEV if d > lim else I_AXDEV_FAST  # the stage that saw it
            dev_f = abs(x[g + i_dev])
            dev_r = abs(x[g + i_dev + 1])
            c[C_AXLE_FLAG] = 0
            c[C_AXLE_FLAG + 1] = 0
            if dev_f > 2.0 * dev_r:
                c[C_AXLE_FLAG] = 1
            elif dev_r > 2.0 * dev_f:
                c[C_AXLE_FLAG + 1] = 1
            else:
                flags = XF_AXLES
        # the axle taken out: its wheels from the other axle's speed and the yaw rate
        for axle in range(2):
            if c[C_AXLE_FLAG + axle] == 0:
                continue
            for k in (2 * axle, 2 * axle + 1):
                side = 1.0 if k % 2 == 0 else -1.0  # ISO: left wheels at y = +E
                if axle == 0:
                    vb = (a_r - side * p[P_EF] * r) * cd + r * p[P_LF] * sd
                else:
                    vb = a_f - side * p[P_ER] * r
                u[ob.OMEGA + k] = vb * (1.0 + slips[k]) / p[P_RR + k]
                c[C_INCONSISTENT_CYCLES + k] += 1
    else:
        c[C_AXLE_FLAG] = 0
        c[C_AXLE_FLAG + 1] = 0
    return flags
