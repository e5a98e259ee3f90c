"""The axles against each other: front/rear consistency of the wheel speeds (every mode).

Part of the integrity monitor (``ecu.runtime.integrity.check_wheels``, whose docstring states
the check): the two axles' speeds at the CG,
    a_f = [(v_FL + v_FR) / 2] / cos d - r L_f tan d,   a_r = (v_RL + v_RR) / 2,
    v_k = w_k R_k / (1 + s_k)  (s_k: the expected slips of the axles' shares of M ax),
where an axle has a wheel the left/right check flagged, from its other wheel carried over half
the track. In mild driving, (a_f - a_r) / v low-passed (G_FR_TAU) beyond G_FR_LIMIT means an
axle is off as a whole (both its wheels mis-scaled: a wrong tire size on one axle); the axle
that moved away from a speed reference (ax integrated, pulled to the wheels over G_FR_REF_TAU)
is the one, when it moved at least twice as far as the other. Float states in
``x[X_INTEG + I_FR:]``; the axle flags in C_AXLE_FLAG, XF_AXLES where it cannot tell.
"""

from __future__ import annotations

import math

from common.jit import kernel
from ecu.observer import slots as ob
from ecu.observer.params import P_EF, P_ER, P_LF, P_RR
from ecu.runtime.crosscheck import XF_AXLES
from ecu.runtime.slots import (
    C_AXLE_FLAG,
    C_INCONSISTENT,
    C_INCONSISTENT_CYCLES,
    C_XFLAGS,
    G_CONS_VMIN,
    G_FR_LIMIT,
    G_FR_REF_TAU,
    G_FR_TAU,
)

# float states (relative to ob.X_INTEG), between integrity's and crosscheck's
I_FR = 35  # [-] low-passed front/rear disagreement of the axles' speeds at the CG (mild)
I_VREF = 36  # [m/s] speed reference: ax integrated, pulled slowly to the wheels
I_AXDEV = 37  # 2: low-passed deviation of each axle's speed from the reference [-]
I_VREF_SET = 39  # 1 once I_VREF holds a value
DT = 0.01  # [s] ECU cycle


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
    if mild:
        x[g + I_FR] += a * ((a_f - a_r) / v - x[g + I_FR])
        x[g + I_AXDEV] += a * ((a_f - x[g + I_VREF]) / v - x[g + I_AXDEV])
        x[g + I_AXDEV + 1] += a * ((a_r - x[g + I_VREF]) / v - x[g + I_AXDEV + 1])
    d = abs(x[g + I_FR])
    was = c[C_AXLE_FLAG] + c[C_AXLE_FLAG + 1] > 0 or (c[C_XFLAGS] & XF_AXLES) != 0
    if d > cfg[G_FR_LIMIT] or (was and (d > 0.5 * cfg[G_FR_LIMIT] or not mild)):
        if not was or (c[C_XFLAGS] & XF_AXLES) != 0:
            dev_f = abs(x[g + I_AXDEV])
            dev_r = abs(x[g + I_AXDEV + 1])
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
