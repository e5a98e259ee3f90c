"""The vehicle model of paper section 2 as compiled kernels, with the SPEC section 4 errata fixed.

One right-hand side, ``deriv``, serves three users (``kind``):
    KIND_PAPER     the UIO of eq. 47/48 (slip from the MEASURED wheel speeds, G_X = 0)
    KIND_EXTENDED  the same plus yaw-rate / lateral-acceleration corrections and lagged loads
    KIND_OPEN      the open-loop "BO" model of eq. 17: known torques, wheel speeds integrate freely

Equations (paper numbering), state/input/output slots in ``ecu.observer.slots``, parameters in
``ecu.observer.params`` (``P_*``):
    eq. 1   chassis: M dVx = sum(Fx cos d - Fy sin d) - F_drag + M r Vy
                     M dVy = sum(Fx sin d + Fy cos d) - M r Vx
                     Izz dr = sum_ij (x_ij Fyb_ij - y_ij Fxb_ij)
    eq. 2   wheel: Iw dw = -R_l Fx + T
    eq. 4-12 slips: g_l = (w R_r - v_lon) / v_lon, g_t = tan(beta_ij), g = sqrt(g_l^2 + g_t^2)
    eq. 13  Burckhardt: mu(g) = c1 (1 - exp(-c2 g)) - c3 g
    eq. 14  relaxation: dF = (|v_lon| / sigma) (F0 - F)
    eq. 15  F_x0 = (g_l / g) mu(g) Fz, F_y0 = (g_t / g) mu(g) Fz
    eq. 16  loads from measured ax, ay (quasi-static)
Departures from the paper (SPEC section 4 errata), each also commented where it is coded:
    1 yaw moment with cos(delta) for the lateral forces (written in the general x Fyb - y Fxb form)
    2 both Fx and Fy relax with the wheel's rolling speed |v_lon| / sigma
    3 F_x0 numerator is g_l; at g = 0 the limit mu/g -> c1 c2 - c3
    4 eq. 16 uses the half-track: per wheel dFz = share M h ay / (2 E)
    5 wheel-frame longitudinal speed v_lon = (Vx - r y) cos d + (Vy + r x) sin d
    6 exact slip angle beta_ij = d - atan2(Vy + r x, Vx - r y); tan(beta_ij) = -v_lat / v_lon
    7 every wheel uses its own parameters and states (no index typos)
    8 psi = integral of r
    9 aerodynamic drag acts on the body (Vx equation), not on the wheels
   10 hypothesis 3 (contraction of X) needs v_lon > 0 and the rising branch of mu(g): the slip
      denominators are guarded and wheels past the friction peak are flagged (``QUALITY``)
Guards: max(|v_lon|, v_min) in slip denominators and the relaxation speed, Fz >= 0, mu(g) evaluated
at g <= g_max and never negative (the c3 g term would turn it negative for huge slips).
"""

from __future__ import annotations

import math

from ecu.jit import kernel
from ecu.observer.params import (
    P_C1,
    P_C2,
    P_C3,
    P_DRAG,
    P_EF,
    P_ER,
    P_EXT_H,
    P_EXT_K_FY,
    P_EXT_K_R,
    P_EXT_K_RVY,
    P_EXT_K_VY,
    P_G,
    P_G_MAX,
    P_GPEAK,
    P_H,
    P_IW,
    P_IZZ,
    P_LF,
    P_LOAD_TAU,
    P_LR,
    P_M,
    P_PITCH_GRAD,
    P_RL,
    P_ROLL_GRAD,
    P_ROLL_SHARE_F,
    P_RR,
    P_SIGX,
    P_SIGY,
    P_THETA,
    P_V_LOW,
    P_V_MIN,
)
from ecu.observer.slots import (
    AX,
    AX_MODEL,
    AXF,
    AY,
    AY_MODEL,
    AYF,
    DELTA,
    FX,
    FY,
    FZ,
    MU,
    OMEGA,
    PSI,
    Q_NOT_OBSERVABLE,
    Q_OK,
    Q_PAST_PEAK,
    QUALITY,
    SIDESLIP,
    SLIP,
    SLIP_ANGLE,
    SLIP_L,
    V_LON,
    VX,
    VY,
    YAW_ACC,
    YAW_RATE,
    R,
    T,
    W,
)

KIND_PAPER = 0
KIND_EXTENDED = 1
KIND_OPEN = 2

MU_OVER_G_EPS = 1e-9  # [-] below this resultant slip use the g -> 0 limit of mu/g


@kernel
def burckhardt_mu(g: float, c1: float, c2: float, c3: float) -> float:
    """mu(g) = c1 (1 - exp(-c2 g)) - c3 g (eq. 13)."""
    return c1 * (1.0 - math.exp(-c2 * g)) - c3 * g


@kernel
def mu_over_g(g: float, c1: float, c2: float, c3: float, g_max: float) -> float:
    """mu(g) / g with the g = 0 limit c1 c2 - c3 (erratum 3); mu taken at min(g, g_max), >= 0."""
    if g < MU_OVER_G_EPS:
        return c1 * c2 - c3
    ge = g if g < g_max else g_max
    mu = burckhardt_mu(ge, c1, c2, c3)
    if mu < 0.0:
        mu = 0.0
    return mu / g


@kernel
def wheel_position(p, k: int):
    """(x, y) of wheel k's contact point from the CG [m]; left wheels at y = +E (ISO)."""
    xk = p[P_LF] if k < 2 else -p[P_LR]
    e = p[P_EF] if k < 2 else p[P_ER]
    yk = e if (k % 2) == 0 else -e
    return xk, yk


@kernel
def wheel_load(p, k: int, ax: float, ay: float, share_f: float, h_lat: float) -> float:
    """Fz of wheel k from ax, ay (eq. 16 with erratum 4), clamped >= 0 [N].

    Front: Lr M g / (2L) - M h ax / (2L) -/+ share_f M h_lat ay / (2 E_F) (left -, right +);
    rear:  Lf M g / (2L) + M h ax / (2L) -/+ (1 - share_f) M h_lat ay / (2 E_R). The paper's
    share_f is Lr / L and h_lat = h (erratum 4: E is the half-track, so its lateral term was
    twice too large); the extended mode may set both (roll-stiffness split, roll compliance).
    """
    m = p[P_M]
    h = p[P_H]
    lf = p[P_LF]
    lr = p[P_LR]
    wb = lf + lr
    side = -1.0 if (k % 2) == 0 else 1.0
    if k < 2:
        fz = lr * m * p[P_G] / (2.0 * wb) - m * h * ax / (2.0 * wb)
        fz += side * share_f * m * h_lat * ay / (2.0 * p[P_EF])
    else:
        fz = lf * m * p[P_G] / (2.0 * wb) + m * h * ax / (2.0 * wb)
        fz += side * (1.0 - share_f) * m * h_lat * ay / (2.0 * p[P_ER])
    return fz if fz > 0.0 else 0.0  # guard: a lifted wheel carries no load


@kernel
def tilt_compensated(u, p):
    """(ax, ay) [m/s^2] of the CG from the accelerometers, gravity of body pitch/roll removed.

    Extended mode only. An accelerometer on a body rolled by phi (right side down in a left
    turn) reads ay + g sin(phi); with phi = k_roll ay (quasi-static roll gradient) the kinematic
    ay is ay_m / (1 + g k_roll); pitch likewise (nose down by k_pitch per m/s^2 of braking).
    """
    ax = u[AX] / (1.0 + p[P_G] * p[P_PITCH_GRAD])
    ay = u[AY] / (1.0 + p[P_G] * p[P_ROLL_GRAD])
    return ax, ay


@kernel
def load_inputs(x, s: int, u, p, kind: int):
    """(ax, ay, front share, lateral height) of the loads: paper eq. 16 or extended mode's."""
    if kind == KIND_EXTENDED:
        return x[s + AXF], x[s + AYF], p[P_ROLL_SHARE_F], p[P_EXT_H]
    return u[AX], u[AY], p[P_LR] / (p[P_LF] + p[P_LR]), p[P_H]


@kernel
def deriv(x, s: int, d: int, u, p, kind: int, y, write_y: bool) -> None:
    """dx/dt of the state held at x[s : s + N_ODE], written to x[d : d + N_ODE].

    With ``write_y`` the derived outputs of this state are written to ``y`` (FZ, slips, mu,
    quality, v_lon, AX/AY_MODEL, YAW_ACC, SIDESLIP). Allocation-free: scalars only.
    """
    vx = x[s + VX]
    vy = x[s + VY]
    r = x[s + R]
    m = p[P_M]
    vmin = p[P_V_MIN]
    gmax = p[P_G_MAX]
    theta = p[P_THETA]
    ax_l, ay_l, share_f, h_lat = load_inputs(x, s, u, p, kind)
    # T is unobservable at standstill (eq. 2 has no Fx information): freeze T^ below v_low.
    observable = abs(vx) >= p[P_V_LOW]
    sum_fxb = 0.0
    sum_fyb = 0.0
    mz = 0.0
    sum_fz = 0.0
    for k in range(4):
        xk, yk = wheel_position(p, k)
        dl = u[DELTA + k]
        cd = math.cos(dl)
        sd = math.sin(dl)
        # Erratum 5: contact-point velocity in the wheel frame (eq. 7 is its first-order form).
        vxb = vx - r * yk
        vyb = vy + r * xk
        v_lon = vxb * cd + vyb * sd
        v_lat = -vxb * sd + vyb * cd
        fz = wheel_load(p, k, ax_l, ay_l, share_f, h_lat)
        sum_fz += fz
        # Observer: f_X uses the MEASURED wheel speed (eq. 47: f(x1 = y, X^, u)); open loop: own.
        w_slip = x[s + W + k] if kind == KIND_OPEN else u[OMEGA + k]
        # Guard (hypothesis 3, erratum 10): slip denominator and relaxation speed >= v_min.
        den = abs(v_lon)
        if den < vmin:
            den = vmin
        gl = (w_slip * p[P_RR + k] - v_lon) / den  # eq. 4
        gt = -v_lat / den  # eq. 8 with the exact slip angle of erratum 6: tan(beta_ij)
        g = math.sqrt(gl * gl + gt * gt)  # eq. 12
        c1 = p[P_C1 + k]
        c2 = p[P_C2 + k]
        c3 = p[P_C3 + k]
        mog = mu_over_g(g, c1, c2, c3, gmax)
        fx0 = gl * mog * fz  # eq. 15, erratum 3: numerator g_l (not g)
        fy0 = gt * mog * fz
        fx = x[s + FX + k]
        fy = x[s + FY + k]
        # Erratum 2: both forces relax with the rolling speed |v_lon| / sigma (eq. 14 as printed
        # uses Vx and Vy; Vy freezes Fy when driving straight).
        x[d + FX + k] = den / p[P_SIGX + k] * (fx0 - fx)
        x[d + FY + k] = den / p[P_SIGY + k] * (fy0 - fy)
        fxb = fx * cd - fy * sd
        fyb = fx * sd + fy * cd
        sum_fxb += fxb
        sum_fyb += fyb
        # Erratum 1: the moment of the body-frame force at (x, y); lateral forces enter with
        # cos(delta) (the paper prints sin).
        mz += xk * fyb - yk * fxb
        # Eq. 2 / 47, erratum 7: every wheel with its own inertia, radius, force and torque.
        iw = p[P_IW + k]
        dw = (-p[P_RL + k] * fx + x[s + T + k]) / iw
        dt_hat = 0.0
        if kind != KIND_OPEN:
            e = u[OMEGA + k] - x[s + W + k]
            dw += 2.0 * theta * e  # eq. 47: 2 theta D (y - x1^)
            if observable:
                # Eq. 47 second line, as a derivative (SPEC 4): G1+ = diag(Iw).
                dt_hat = theta * theta * iw * e
        x[d + W + k] = dw
        x[d + T + k] = dt_hat
        if write_y:
            y[FZ + k] = fz
            y[SLIP_L + k] = gl
            y[SLIP_ANGLE + k] = dl - math.atan2(vyb, vxb)  # erratum 6, atan2 form
            y[SLIP + k] = g
            y[MU + k] = mog * g
            y[V_LON + k] = v_lon
            q = Q_OK
            if g > p[P_GPEAK + k]:
                q = Q_PAST_PEAK  # hypothesis 3 fails past the peak: the estimate may drift
            if kind != KIND_OPEN and not observable:
                q = Q_NOT_OBSERVABLE
            y[QUALITY + k] = q
    # Erratum 9: aerodynamic drag on the body (F_drag = 0.5 rho Cd A Vx |Vx|).
    ax_m = (sum_fxb - p[P_DRAG] * vx * abs(vx)) / m
    ay_m = sum_fyb / m
    x[d + VX] = ax_m + r * vy  # eq. 1
    x[d + VY] = ay_m - r * vx
    x[d + R] = mz / p[P_IZZ]
    x[d + PSI] = r  # erratum 8: psi^ = integral of r^ (open loop)
    x[d + AXF] = 0.0
    x[d + AYF] = 0.0
    if kind == KIND_EXTENDED:
        # Beyond the paper: the measured yaw rate and lateral acceleration correct X^.
        e_r = u[YAW_RATE] - r
        ax_c, ay_c = tilt_compensated(u, p)
        e_ay = ay_c - ay_m
        x[d + R] += p[P_EXT_K_R] * e_r
        # Blend (dimensionless): dVy = (1 - k) ay^ + k ay_meas - r Vx + k_rvy e_r.
        x[d + VY] += p[P_EXT_K_VY] * e_ay + p[P_EXT_K_RVY] * e_r
        kfy = p[P_EXT_K_FY] * m * e_ay
        if sum_fz > 0.0:
            for k in range(4):
                # Share the missing lateral force by load (the wheels' share of the grip).
                x[d + FY + k] += kfy * wheel_load(p, k, ax_l, ay_l, share_f, h_lat) / sum_fz
        tau = p[P_LOAD_TAU]
        if tau > 0.0:
            # Dynamic load transfer: the body's roll/pitch lag the accelerations.
            x[d + AXF] = (ax_c - x[s + AXF]) / tau
            x[d + AYF] = (ay_c - x[s + AYF]) / tau
    if write_y:
        y[AX_MODEL] = ax_m
        y[AY_MODEL] = ay_m
        y[YAW_ACC] = x[d + R]
        y[SIDESLIP] = math.atan2(vy, vx)  # eq. 6 with atan2
