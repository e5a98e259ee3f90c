"""The vehicle model of paper section 2 as compiled kernels, with the SPEC section 4 errata fixed.

One right-hand side, ``deriv``, serves three users (``kind``):
    KIND_PAPER     the UIO of eq. 47/48 (slip from the MEASURED wheel speeds, G_X = 0)
    KIND_EXTENDED  the same plus yaw-rate / acceleration corrections, lagged loads, slip from w^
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
Extended mode (KIND_EXTENDED, beyond the paper; each term is commented where it is coded):
    slip    g_l = (w^ R_r - v_lon) / v_lon with the observer's OWN wheel speed w^ instead of the
            measured w: the toothed-wheel speed carries ~0.09 rad/s RMS of period-measurement
            and tooth-pitch ripple, which eq. 15 turns into ~+-300 N of F^x (slip stiffness
            ~80 kN); w^ follows w through the 2 theta / theta^2 correction (a double pole at
            -theta), so the ripple above ~theta is attenuated. In steady phases w^ = w (no
            bias); at a torque step w^ lags w while T^ is learnt, which the ax force balance
            and the Vx blend below cover (measured: F^x error halved on the realistic sensors).
    relax   dFx = (|v_lon| / sigma_x,ext) (F_x0 - Fx) + k_fx M e_ax Fz_ij / sum Fz, with its own
            relaxation length (a low-pass of the remaining ripple, in distance: 1 m is 50 ms at
            70 km/h) and the longitudinal force balance (eq. 1, first line, as a measurement):
            e_ax = (ax_meas,c - b_ax) - (sum Fxb - F_drag) / M. The ax error is shared by load
            like the ay error of Fy (the grip each wheel can give). Left/right split by load
            measured better (yaw) than per axle.
    offset  db_ax = (ax_meas,c - ax_tire - b_ax) / tau_b, ax_tire = (sum Fxb0 - F_drag) / M
            from eq. 15 with the MEASURED wheel speeds (the paper's slip: noisy, which tau_b
            averages, but free of w^'s lag at torque steps, which would otherwise leak into
            b_ax): b_ax is the slow disagreement of the accelerometer with the tire model
            (sensor bias, the pitch-gravity model on a sensor without gravity, tire-fit bias).
            Removing it, the ax correction acts only on the content faster than tau_b (a
            complementary filter): the wheel speeds stay the speed anchor and an ax bias cannot
            drive Vx^ away (an uncorrected bias b would offset Vx^ by ~(sigma k_fx / v) M b v /
            (4 C_s), C_s the slip stiffness).
    Vx      dVx = (1 - k_vx) ax^ + k_vx (ax_meas,c - b_ax) + r Vy (a blend like k_vy's): the
            speed follows the accelerometer through torque steps, where F^x lags.
    tilt    ax_meas,c = ax_m - g k_pitch AXF, ay_meas,c = ay_m - g k_roll AYF: the body's pitch
            and roll follow the low-passed accelerations (the load-transfer lag tau_load), not
            the present ones (``tilt_compensated_lagged``; quasi-static when tau_load = 0).
    yaw/ay  dr += k_r (r_meas - r), dVy += k_vy e_ay + k_rvy e_r, dFy_ij += k_fy M e_ay Fz_ij/sum Fz
    loads   eq. 16 from ax, ay low-passed with tau_load, roll-stiffness front share, effective
            load-transfer height; ax, ay compensated for the gravity of body pitch and roll.
Every extended term is zero in the paper mode (the paper observer is unchanged) and vanishes at
the truth in steady phases (tests/observer/test_uio.py, test_extended_longitudinal.py).
Guards: max(|v_lon|, v_min) in slip denominators and the relaxation speed, Fz >= 0, mu(g) evaluated
at g <= g_max and never negative (the c3 g term would turn it negative for huge slips).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer.params import (
    P_C1,
    P_C2,
    P_C3,
    P_DRAG,
    P_EF,
    P_ER,
    P_EXT_AX_TAU,
    P_EXT_H,
    P_EXT_K_FX,
    P_EXT_K_FY,
    P_EXT_K_R,
    P_EXT_K_RVY,
    P_EXT_K_VX,
    P_EXT_K_VY,
    P_EXT_SIGX,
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
from vecu.ecu.observer.slots import (
    AX,
    AX_MODEL,
    AXF,
    AY,
    AY_MODEL,
    AYF,
    BAX,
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
def tilt_compensated_lagged(x, s: int, u, p):
    """(ax, ay) [m/s^2] like ``tilt_compensated``, with the body's pitch and roll lagging.

    The body pitches and rolls on its suspension with the same lag as the load transfer: the
    angles follow the low-passed accelerations x[AXF], x[AYF] (tau_load), not the present ones,
    so ax = ax_m - g k_pitch AXF, ay = ay_m - g k_roll AYF (the quasi-static form when settled).
    Beyond the paper (extended mode only).
    """
    ax = u[AX] - p[P_G] * p[P_PITCH_GRAD] * x[s + AXF]
    ay = u[AY] - p[P_G] * p[P_ROLL_GRAD] * x[s + AYF]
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
    sum_fx0b = 0.0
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
        # Paper observer: f_X uses the MEASURED wheel speed (eq. 47: f(x1 = y, X^, u)); open
        # loop: its own. Extended mode (departure): the estimate w^, a filtered measurement,
        # because the ABS ripple enters the slip directly (module docstring, "slip").
        w_slip = u[OMEGA + k] if kind == KIND_PAPER else x[s + W + k]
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
        if kind == KIND_EXTENDED:
            # The ax offset's reference: eq. 15 with the MEASURED wheel speed (the paper's
            # slip), noisy but without w^'s lag at torque steps; tau_b averages the noise.
            glm = (u[OMEGA + k] * p[P_RR + k] - v_lon) / den
            gm = math.sqrt(glm * glm + gt * gt)
            mogm = mu_over_g(gm, c1, c2, c3, gmax)
            sum_fx0b += (glm * cd - gt * sd) * mogm * fz
        # Erratum 2: both forces relax with the rolling speed |v_lon| / sigma (eq. 14 as printed
        # uses Vx and Vy; Vy freezes Fy when driving straight).
        # Extended mode: its own longitudinal relaxation length (a low-pass of the ABS ripple).
        sigx = p[P_EXT_SIGX + k] if kind == KIND_EXTENDED else p[P_SIGX + k]
        x[d + FX + k] = den / sigx * (fx0 - fx)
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
    x[d + BAX] = 0.0
    if kind == KIND_EXTENDED:
        # Beyond the paper: the measured yaw rate and accelerations correct X^.
        e_r = u[YAW_RATE] - r
        tau = p[P_LOAD_TAU]
        if tau > 0.0:
            # The body pitches/rolls with the load-transfer lag: gravity seen with that lag.
            ax_c, ay_c = tilt_compensated_lagged(x, s, u, p)
        else:
            ax_c, ay_c = tilt_compensated(u, p)
        e_ay = ay_c - ay_m
        # Longitudinal force balance: the compensated ax minus its slow offset b_ax.
        e_ax = ax_c - x[s + BAX] - ax_m
        # Blend (dimensionless): dVx = (1 - k) ax^ + k (ax_meas - b_ax) + r Vy.
        x[d + VX] += p[P_EXT_K_VX] * e_ax
        x[d + R] += p[P_EXT_K_R] * e_r
        # Blend (dimensionless): dVy = (1 - k) ay^ + k ay_meas - r Vx + k_rvy e_r.
        x[d + VY] += p[P_EXT_K_VY] * e_ay + p[P_EXT_K_RVY] * e_r
        kfy = p[P_EXT_K_FY] * m * e_ay
        kfx = p[P_EXT_K_FX] * m * e_ax
        if sum_fz > 0.0:
            for k in range(4):
                # Share the missing lateral and longitudinal force by load (each wheel's share
                # of the grip).
                sh = wheel_load(p, k, ax_l, ay_l, share_f, h_lat) / sum_fz
                x[d + FY + k] += kfy * sh
                x[d + FX + k] += kfx * sh  # wheel frame; body frame x cos(delta) ~ 1
        if tau > 0.0:
            # Dynamic load transfer: the body's roll/pitch lag the accelerations.
            x[d + AXF] = (ax_c - x[s + AXF]) / tau
            x[d + AYF] = (ay_c - x[s + AYF]) / tau
        tau_b = p[P_EXT_AX_TAU]
        if tau_b > 0.0:
            # Slow offset of the accelerometer against the tire model's force balance.
            ax_tire = (sum_fx0b - p[P_DRAG] * vx * abs(vx)) / m
            x[d + BAX] = (ax_c - ax_tire - x[s + BAX]) / tau_b
    if write_y:
        y[AX_MODEL] = ax_m
        y[AY_MODEL] = ay_m
        y[YAW_ACC] = x[d + R]
        y[SIDESLIP] = math.atan2(vy, vx)  # eq. 6 with atan2
