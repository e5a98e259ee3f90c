"""The ekf mode's vehicle model: process step, loads, suspension filters and tire model (kernels).

Beyond the paper (which keeps it as its own mode), this is the model a production estimator
needs on a real car; state slots in ``ecu.observer.ekf_slots``, parameters ``P_K_*`` in
``ecu.observer.ekf_params`` and the vehicle's ``P_*`` of ``ecu.observer.params``.

Process (explicit Euler over ``dt``, inputs held; paper eq. 1 and 2 with the SPEC errata):
    dw_ij = (T_ij - R_l Fx_ij) / Iw                              eq. 2 (erratum 7: own wheel)
    dVx   = (sum(Fx cos d - Fy sin d) - F_drag) / M + r Vy       eq. 1 (erratum 9: drag on body)
    dVy   = sum(Fx sin d + Fy cos d) / M - r Vx                  eq. 1
    dr    = sum(x_ij Fyb_ij - y_ij Fxb_ij) / Izz                  eq. 1 with erratum 1
    dT    = Tdot,  dTdot = -Tdot / tau_T                          torque ramps (Gauss-Markov rate)
    dFx = dFy = 0, offsets constant                              random walks (their noise in
                                                                  ``ecu.observer.ekf``)
(and, once per cycle in ``ecu.observer.ekf`` step 1, T_ij -= f_rr R dFz_ij: the rolling
resistance of each wheel's own load, which the brake and drive patterns cannot part)
Departure from the paper: Fx and Fy are not relaxed towards the tire model (eq. 14): the tire
model is a pseudo-measurement of them instead (``tire_of_state``), so that the force balance
(ax, ay), the yaw acceleration (gyro) and the torque structure can correct a tire model that is
off, and the stiff slip-to-force loop leaves the integration (Euler at 10 ms is stable).

Loads (the paper's eq. 16 is quasi-static; a body rolls, pitches and heaves): a unity-gain
second-order filter per axis, driven by the tilt-compensated accelerations (roll
``roll_frequency`` / ``roll_damping``, pitch likewise), a third one driven by ay^2 (heave: the
jacking forces of the lateral forces lift or push down the body, and it bounces), and per wheel
    Fz = c0 + c1 ax + c2 axf + c3 ay + c4 ayf + c5 axf'/w_p + c6 ayf'/w_r + c7 ayf|ayf| + c8 axf ayf
         + c9 h + c10 h'/w_h
c0 are the static loads (given, not computed from geometry), c1..c4 the direct and lagged
transfer, c5, c6 the suspension dampers' share (body pitch and roll rates), c7, c8 the
nonlinearity, c9, c10 the heave; all identified by ``vecu identify``. (Without the heave terms
the worst load error of a sine with dwell on CommonRoad vehicle 1 was 33 daN, 23 with them,
the total load swinging +-700 N after the steering reversal.) Body roll = roll_gradient ayf
(right side down in a left turn), nose-down pitch = -pitch_gradient axf: the accelerometers read
ay + g sin(roll) and ax - g sin(pitch) (when ``imu_gravity``).

Tire (a Magic-Formula shape with load-dependent peaks and combined-slip weighting, per unit of
load; slips as eq. 4 and 9 with errata 5 and 6):
    kappa = (w R_r - v_lon) / max(|v_lon|, v_min),  alpha = atan(-v_lat / max(|v_lon|, v_min))
    Fx0 = Fz Dx sin(Cx atan(Bx k - Ex (Bx k - atan(Bx k)))) cos(Ccx atan(Bcx alpha))
    Fy0 = Fz [Dy sin(Cy atan(By a - Ey (By a - atan(By a)))) cos(Ccy atan(Bcy kappa))
              + camber_roll roll_side]
with D = peak (1 + load_peak dfz), B = K / (C D), K_y = stiffness_y (1 + load_stiffness_y dfz),
dfz = (Fz - Fz_nominal) / Fz_nominal; roll_side is the body roll seen by the wheel's camber.
Beyond that, the camber of the suspension's travel in pitch and heave (``camber_heave``):
    Fy_ij += s_j c_i (Fz_iL + Fz_iR - c0_iL - c0_iR) / 2,   s_L = +1, s_R = -1
with c_i of axle i (``camber_heave_front`` / ``_rear``, 0 if the file has none): both wheels
of an axle travel alike, their camber changes oppositely, and the two forces cancel in ay, so
only the model can say them (CommonRoad vehicle 1, hard straight braking: FL +313 N, FR -247
N at zero slip angle; identified c front, rear: vehicle 1 0.22, 0.07; vehicle 2 0.15, 0.15).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_params import (
    N_LOAD,
    P_K_BBAL,
    P_K_DSPLIT,
    P_K_GRAV,
    P_K_LOADS,
    P_K_TAU_T,
    P_KS_HEAVE_W,
    P_KS_HEAVE_Z,
    P_KS_PITCH_GRAD,
    P_KS_PITCH_W,
    P_KS_PITCH_Z,
    P_KS_ROLL_GRAD,
    P_KS_ROLL_W,
    P_KS_ROLL_Z,
    P_KT_CAMBER_HEAVE,
    P_KT_CAMBER_ROLL,
    P_KT_COMB_BX,
    P_KT_COMB_BY,
    P_KT_COMB_CX,
    P_KT_COMB_CY,
    P_KT_CURV_X,
    P_KT_CURV_Y,
    P_KT_LOAD_PEAK_X,
    P_KT_LOAD_PEAK_Y,
    P_KT_LOAD_STIFF_Y,
    P_KT_NOMINAL_LOAD,
    P_KT_PEAK_X,
    P_KT_PEAK_Y,
    P_KT_SHAPE_X,
    P_KT_SHAPE_Y,
    P_KT_STIFF_X,
    P_KT_STIFF_Y,
)
from vecu.ecu.observer.ekf_slots import (
    A_AXF,
    A_AXF_D,
    A_AYF,
    A_AYF_D,
    A_FZ,
    A_HF,
    A_HF_D,
    KBAX,
    KBAY,
    KBR,
    KDT,
    KFX,
    KFY,
    KR,
    KT,
    KVX,
    KVY,
    KW,
)
from vecu.ecu.observer.params import (
    P_DRAG,
    P_EF,
    P_ER,
    P_G,
    P_IW,
    P_IZZ,
    P_LF,
    P_LR,
    P_M,
    P_RL,
    P_RR,
    P_V_MIN,
)


@kernel
def wheel_xy(p, k: int):
    """(x, y) of wheel k's contact point from the CG [m]; left wheels at y = +E (ISO)."""
    xk = p[P_LF] if k < 2 else -p[P_LR]
    e = p[P_EF] if k < 2 else p[P_ER]
    return xk, (e if (k % 2) == 0 else -e)


@kernel
def torque_pattern(p, i: int, j: int) -> float:
    """Covariance pattern of torques i, j per unit: the brake pattern (the brake balance, the
    two wheels of an axle alike) plus the drive pattern (the drive split, an open
    differential)."""
    bf, df = p[P_K_BBAL], p[P_K_DSPLIT]
    bi = 0.5 * (bf if i < 2 else 1.0 - bf)
    di = 0.5 * (df if i < 2 else 1.0 - df)
    bj = 0.5 * (bf if j < 2 else 1.0 - bf)
    dj = 0.5 * (df if j < 2 else 1.0 - df)
    return bi * bj + di * dj


@kernel
def tire_forces(p, kappa: float, alpha: float, fz: float, roll: float):
    """(Fx0, Fy0) [N] of the tire model (module docstring) at load ``fz`` and body ``roll``."""
    fz = fz if fz > 0.0 else 0.0
    fzn = p[P_KT_NOMINAL_LOAD]
    dfz = (fz - fzn) / fzn
    dx = p[P_KT_PEAK_X] * (1.0 + p[P_KT_LOAD_PEAK_X] * dfz)
    dy = p[P_KT_PEAK_Y] * (1.0 + p[P_KT_LOAD_PEAK_Y] * dfz)
    dx = dx if dx > 0.05 else 0.05
    dy = dy if dy > 0.05 else 0.05
    cx, ex = p[P_KT_SHAPE_X], p[P_KT_CURV_X]
    cy, ey = p[P_KT_SHAPE_Y], p[P_KT_CURV_Y]
    bx = p[P_KT_STIFF_X] / (cx * dx)
    by = p[P_KT_STIFF_Y] * (1.0 + p[P_KT_LOAD_STIFF_Y] * dfz) / (cy * dy)
    bk = bx * kappa
    fx0 = dx * math.sin(cx * math.atan(bk - ex * (bk - math.atan(bk))))
    ba = by * alpha
    fy0 = dy * math.sin(cy * math.atan(ba - ey * (ba - math.atan(ba))))
    gx = math.cos(p[P_KT_COMB_CX] * math.atan(p[P_KT_COMB_BX] * alpha))
    gy = math.cos(p[P_KT_COMB_CY] * math.atan(p[P_KT_COMB_BY] * kappa))
    return fz * fx0 * gx, fz * (fy0 * gy + p[P_KT_CAMBER_ROLL] * roll)


@kernel
def camber_heave(p, aux, k: int) -> float:
    """Wheel k's lateral force from the camber its axle's travel gives [N]: the axle's
    coefficient (``camber_heave_front`` / ``_rear``) times the axle's mean load change (the
    loads in ``aux[A_FZ]`` over the static c0), the right wheel's negated (module docstring)."""
    a = k - (k % 2)
    c = P_K_LOADS + N_LOAD * a
    dfz = 0.5 * (aux[A_FZ + a] + aux[A_FZ + a + 1] - p[c] - p[c + N_LOAD])
    f = p[P_KT_CAMBER_HEAVE + (0 if k < 2 else 1)] * dfz
    return f if k % 2 == 0 else -f


@kernel
def tire_of_state(xk, p, k: int, delta, fz: float, roll: float, cam: float):
    """Tire model of wheel k at the EKF state ``xk`` (slips from its w, Vx, Vy, r), plus
    ``cam``, its axle's camber thrust (``camber_heave``), in Fy."""
    xw, yw = wheel_xy(p, k)
    cd = math.cos(delta[k])
    sd = math.sin(delta[k])
    vxb = xk[KVX] - xk[KR] * yw
    vyb = xk[KVY] + xk[KR] * xw
    v_lon = vxb * cd + vyb * sd  # erratum 5
    v_lat = -vxb * sd + vyb * cd
    den = abs(v_lon)
    if den < p[P_V_MIN]:
        den = p[P_V_MIN]  # guard (erratum 10)
    kappa = (xk[KW + k] * p[P_RR + k] - v_lon) / den  # eq. 4
    alpha = math.atan(-v_lat / den)  # eq. 9, erratum 6
    fx0, fy0 = tire_forces(p, kappa, alpha, fz, roll)
    return fx0, fy0 + cam


@kernel
def wheel_trig(delta, cs) -> None:
    """cs[2 k], cs[2 k + 1] := cos, sin of road-wheel angle k [rad] (``process_step``'s)."""
    for k in range(4):
        cs[2 * k] = math.cos(delta[k])
        cs[2 * k + 1] = math.sin(delta[k])


@kernel
def process_step(xk, xo, cs, p, dt: float) -> None:
    """One explicit Euler step of the process model (module docstring) from xk into xo; cs:
    the road-wheel angles' cosines and sines (``wheel_trig``), constant over the cycle."""
    vx, vy, r = xk[KVX], xk[KVY], xk[KR]
    sfx = 0.0
    sfy = 0.0
    mz = 0.0
    decay = 1.0 - dt / p[P_K_TAU_T]
    for k in range(4):
        xw, yw = wheel_xy(p, k)
        cd = cs[2 * k]
        sd = cs[2 * k + 1]
        fx = xk[KFX + k]
        fy = xk[KFY + k]
        fxb = fx * cd - fy * sd
        fyb = fx * sd + fy * cd
        sfx += fxb
        sfy += fyb
        mz += xw * fyb - yw * fxb  # erratum 1: the moment of the body-frame force
        xo[KW + k] = xk[KW + k] + dt * (xk[KT + k] - p[P_RL + k] * fx) / p[P_IW + k]
        xo[KFX + k] = fx
        xo[KFY + k] = fy
        xo[KT + k] = xk[KT + k] + dt * xk[KDT + k]
        xo[KDT + k] = xk[KDT + k] * decay
    m = p[P_M]
    xo[KVX] = vx + dt * ((sfx - p[P_DRAG] * vx * abs(vx)) / m + r * vy)
    xo[KVY] = vy + dt * (sfy / m - r * vx)
    xo[KR] = r + dt * mz / p[P_IZZ]
    for i in range(KBR, KDT):
        xo[i] = xk[i]


@kernel
def body_tilt(aux, p):
    """(roll, nose-down pitch) [rad] of the body from the suspension filters."""
    return p[P_KS_ROLL_GRAD] * aux[A_AYF], -p[P_KS_PITCH_GRAD] * aux[A_AXF]


@kernel
def tilt_compensated(ax_m: float, ay_m: float, aux, p):
    """(ax, ay) [m/s^2]: the accelerometer readings without the gravity of roll and pitch."""
    if p[P_K_GRAV] == 0.0:
        return ax_m, ay_m
    roll, pitch = body_tilt(aux, p)
    g = p[P_G]
    return ax_m + g * math.sin(pitch), ay_m - g * math.sin(roll)


@kernel
def body_accels(u, aux, xk, p):
    """(ax, ay) [m/s^2] of the body: the accelerometers without the gravity of roll and pitch
    and without their learnt offsets (what the load model and the body filters take)."""
    ax_c, ay_c = tilt_compensated(u[S.AX], u[S.AY], aux, p)
    return ax_c - xk[KBAX], ay_c - xk[KBAY]


@kernel
def suspension_step(aux, ax: float, ay: float, p, dt: float, n: int) -> None:
    """n Euler steps of dt of the roll and pitch filters, driven by the kinematic ax, ay."""
    wr, zr = p[P_KS_ROLL_W], p[P_KS_ROLL_Z]
    wp, zp = p[P_KS_PITCH_W], p[P_KS_PITCH_Z]
    wh, zh = p[P_KS_HEAVE_W], p[P_KS_HEAVE_Z]
    ay2 = ay * ay
    for _ in range(n):
        aux[A_AYF_D] += dt * (wr * wr * (ay - aux[A_AYF]) - 2.0 * zr * wr * aux[A_AYF_D])
        aux[A_AYF] += dt * aux[A_AYF_D]
        aux[A_AXF_D] += dt * (wp * wp * (ax - aux[A_AXF]) - 2.0 * zp * wp * aux[A_AXF_D])
        aux[A_AXF] += dt * aux[A_AXF_D]
        aux[A_HF_D] += dt * (wh * wh * (ay2 - aux[A_HF]) - 2.0 * zh * wh * aux[A_HF_D])
        aux[A_HF] += dt * aux[A_HF_D]


@kernel
def wheel_load_dynamic(p, aux, k: int, ax: float, ay: float) -> float:
    """Fz of wheel k [N] from the load model (module docstring), clamped >= 0."""
    c = P_K_LOADS + N_LOAD * k  # c0..c10 of wheel k
    axf, ayf = aux[A_AXF], aux[A_AYF]
    fz = (
        p[c]
        + p[c + 1] * ax
        + p[c + 2] * axf
        + p[c + 3] * ay
        + p[c + 4] * ayf
        + p[c + 5] * aux[A_AXF_D] / p[P_KS_PITCH_W]
        + p[c + 6] * aux[A_AYF_D] / p[P_KS_ROLL_W]
        + p[c + 7] * ayf * abs(ayf)
        + p[c + 8] * axf * ayf
        + p[c + 9] * aux[A_HF]
        + p[c + 10] * aux[A_HF_D] / p[P_KS_HEAVE_W]
    )
    return fz if fz > 0.0 else 0.0
