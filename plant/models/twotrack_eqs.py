"""The two-track vehicle model of Ouahi & Saka (paper section 2, eq. 1-17) as plant kernels.

The plant's own implementation of the paper's open-loop "BO" model: known wheel torques drive
the wheels, the tires relax towards the Burckhardt force of their slip, the chassis follows the
force balance. Written from the equations with the SPEC section 4 errata (numbers below); it
shares no code with the ECU's observer (the plant is another supplier).

Frame ISO 8855 (x forward, y left, z up, yaw and steering positive to the left), SI units.
Wheels k = 0..3 are FL, FR, RL, RR.

State ``q`` (``N_Q`` slots, integrated):
    VX, VY    [m/s]    velocity of the CG in the body frame
    R         [rad/s]  yaw rate
    PSI       [rad]    yaw angle, the integral of R (erratum 8: not part of the paper's model)
    wheel k   block ``wheel_slot(k) = WHEEL + N_PER_WHEEL k`` holding
              OMEGA [rad/s] spin, F_LON [N] longitudinal and F_LAT [N] lateral force (wheel frame)
Inputs, held over a step: ``torque`` 4 [N m] resultant wheel torques T_k (drive - brake -
rolling resistance), ``delta`` 4 [rad] road-wheel angles, ``fz`` 4 [N] vertical loads.
Parameters: ``veh`` (``V_*`` slots) and the wheel table ``wh[k, W_*]`` (one row per wheel, so
every wheel has its own inertia, radii, tire and position: erratum 7); built by
``plant.models.twotrack_params``.

Equations (paper numbering; numbers in brackets are the SPEC errata):
    contact point  (x_k, y_k) = (Lf or -Lr, +E left / -E right)
    eq. 5 [5]      u_k = (VX - R y_k, VY + R x_k);  v_lon = u_k . (cos d, sin d),
                   v_lat = u_k . (-sin d, cos d)  (wheel frame; eq. 7 is the first-order form)
    eq. 4          s_lon = (OMEGA R_roll - v_lon) / v_ref,  v_ref = max(|v_lon|, v_guard)
    eq. 8-11 [6]   s_lat = tan(beta_k) = -v_lat / v_ref, beta_k = d - atan2(u_y, u_x) exactly
    eq. 12         s = sqrt(s_lon^2 + s_lat^2)
    eq. 13         mu(s) = c1 (1 - exp(-c2 s)) - c3 s, taken at min(s, s_cap), never negative
    eq. 15 [3]     F_lon0 = s_lon (mu/s) Fz, F_lat0 = s_lat (mu/s) Fz; mu/s -> c1 c2 - c3 at s = 0
    eq. 14 [2]     dF = (v_ref / sigma) (F0 - F), both forces with the rolling speed
    eq. 2          Iw dOMEGA = T - R_load F_lon
    eq. 1 [1, 9]   body force of wheel k: fb_k = (F_lon cos d - F_lat sin d, F_lon sin d +
                   F_lat cos d); M ax = sum fb_x - F_drag, M ay = sum fb_y,
                   F_drag = 0.5 rho Cd A VX |VX| on the body (not the wheels);
                   dVX = ax + R VY, dVY = ay - R VX,
                   Izz dR = sum_k (x_k fb_y,k - y_k fb_x,k)  (lateral forces with cos d)
    eq. 16 [4]     Fz_k = static + per_ax ax + per_ay ay, clamped >= 0 (``wheel_loads``;
                   coefficients with the half-track E: lateral transfer M h ay share / (2 E))
    eq. 17         the above, stacked: the BO model
Integration: classic RK4 of ``q`` over one plant step with the inputs held (``rk4_step``).
All kernels are allocation-free (scalars and the caller's preallocated arrays only).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel

# ---- state q ---------------------------------------------------------------------------------
VX = 0  # [m/s] longitudinal speed of the CG, body frame
VY = 1  # [m/s] lateral speed of the CG, body frame, left positive
R = 2  # [rad/s] yaw rate
PSI = 3  # [rad] yaw angle (integral of R)
WHEEL = 4  # first wheel block
N_PER_WHEEL = 3  # slots per wheel block:
OMEGA = 0  # [rad/s] wheel spin
F_LON = 1  # [N] longitudinal tire force, wheel frame
F_LAT = 2  # [N] lateral tire force, wheel frame
N_Q = WHEEL + 4 * N_PER_WHEEL

# ---- vehicle parameters veh -----------------------------------------------------------------
V_MASS = 0  # [kg] total mass M
V_IZZ = 1  # [kg m^2] yaw inertia
V_DRAG = 2  # [kg/m] 0.5 rho Cd A: F_drag = V_DRAG VX |VX|
V_GUARD = 3  # [m/s] lower bound of the slip denominator and the relaxation speed
V_SLIP_CAP = 4  # [-] resultant slip at which mu is evaluated at most (a locked wheel is 1)
V_ROLL_RES = 5  # [-] rolling-resistance coefficient f_rr (T_rr = f_rr R_load Fz)
N_V = 6

# ---- wheel table wh[k, column] --------------------------------------------------------------
W_POS_X = 0  # [m] contact point ahead of the CG (Lf front, -Lr rear)
W_POS_Y = 1  # [m] contact point left of the CG (+E left, -E right)
W_INERTIA = 2  # [kg m^2] spin inertia Iw
W_R_ROLL = 3  # [m] rolling radius (slip, eq. 4)
W_R_LOAD = 4  # [m] loaded radius (moment of F_lon, eq. 2)
W_SIGMA_X = 5  # [m] longitudinal relaxation length
W_SIGMA_Y = 6  # [m] lateral relaxation length
W_C1 = 7  # [-] Burckhardt c1
W_C2 = 8  # [-] Burckhardt c2
W_C3 = 9  # [-] Burckhardt c3
W_FZ_STATIC = 10  # [N] static load
W_FZ_PER_AX = 11  # [N per m/s^2] load change per longitudinal acceleration
W_FZ_PER_AY = 12  # [N per m/s^2] load change per lateral acceleration
N_W = 13

TINY_SLIP = 1e-9  # [-] below it mu/s takes its s -> 0 limit
RK4_NODE = (0.5, 0.5, 1.0)  # stage k+1 is evaluated at q0 + RK4_NODE[k] dt k_k
RK4_WEIGHT = (1.0, 2.0, 2.0, 1.0)  # q1 = q0 + dt/6 sum RK4_WEIGHT[k] k_k


@kernel
def wheel_slot(k: int) -> int:
    """First slot of wheel ``k``'s block in ``q``."""
    return WHEEL + N_PER_WHEEL * k


@kernel
def friction_per_slip(s: float, c1: float, c2: float, c3: float, s_cap: float) -> float:
    """mu(s) / s of the Burckhardt curve (eq. 13) [-]; at s -> 0 the limit c1 c2 - c3 (erratum 3).

    mu is taken at min(s, s_cap) and never below 0 (the -c3 s term turns negative at huge slip).
    """
    if s < TINY_SLIP:
        return c1 * c2 - c3
    s_eval = s if s < s_cap else s_cap
    mu = c1 * (1.0 - math.exp(-c2 * s_eval)) - c3 * s_eval
    if mu < 0.0:
        mu = 0.0
    return mu / s


@kernel
def wheel_loads(ax: float, ay: float, wh, fz) -> None:
    """Vertical loads fz[k] [N] from the accelerations ax, ay [m/s^2] (eq. 16, erratum 4)."""
    for k in range(4):
        f = wh[k, W_FZ_STATIC] + wh[k, W_FZ_PER_AX] * ax + wh[k, W_FZ_PER_AY] * ay
        fz[k] = f if f > 0.0 else 0.0  # a lifted wheel carries nothing


@kernel
def body_force(f_lon: float, f_lat: float, cos_d: float, sin_d: float):
    """Wheel-frame tire force turned into the body frame by the road-wheel angle [N]."""
    return f_lon * cos_d - f_lat * sin_d, f_lon * sin_d + f_lat * cos_d


@kernel
def accelerations(q, delta, veh):
    """(ax, ay) [m/s^2]: the kinematic accelerations of the force balance (eq. 1, erratum 9)."""
    sum_x = 0.0
    sum_y = 0.0
    for k in range(4):
        b = wheel_slot(k)
        fbx, fby = body_force(q[b + F_LON], q[b + F_LAT], math.cos(delta[k]), math.sin(delta[k]))
        sum_x += fbx
        sum_y += fby
    vx = q[VX]
    m = veh[V_MASS]
    return (sum_x - veh[V_DRAG] * vx * abs(vx)) / m, sum_y / m


@kernel
def derivative(q, dq, torque, delta, fz, veh, wh):
    """dq/dt of the two-track model at ``q`` into ``dq``; returns (ax, ay) [m/s^2] of ``q``."""
    vx = q[VX]
    vy = q[VY]
    r = q[R]
    guard = veh[V_GUARD]
    s_cap = veh[V_SLIP_CAP]
    sum_x = 0.0
    sum_y = 0.0
    yaw_moment = 0.0
    for k in range(4):
        b = wheel_slot(k)
        px = wh[k, W_POS_X]
        py = wh[k, W_POS_Y]
        cos_d = math.cos(delta[k])
        sin_d = math.sin(delta[k])
        # Erratum 5: velocity of the contact point (body frame), then in the wheel frame.
        ux = vx - r * py
        uy = vy + r * px
        v_lon = ux * cos_d + uy * sin_d
        v_lat = uy * cos_d - ux * sin_d
        # Erratum 10's guard: the slip denominator and the relaxation speed stay >= v_guard.
        v_ref = abs(v_lon)
        if v_ref < guard:
            v_ref = guard
        s_lon = (q[b + OMEGA] * wh[k, W_R_ROLL] - v_lon) / v_ref  # eq. 4
        s_lat = -v_lat / v_ref  # eq. 8, erratum 6: tan(d - atan2(uy, ux)) = -v_lat / v_lon
        s = math.sqrt(s_lon * s_lon + s_lat * s_lat)  # eq. 12
        grip = friction_per_slip(s, wh[k, W_C1], wh[k, W_C2], wh[k, W_C3], s_cap) * fz[k]
        f_lon = q[b + F_LON]
        f_lat = q[b + F_LAT]
        # Eq. 14, erratum 2: both forces relax over the distance rolled (rate v_ref / sigma);
        # eq. 15, erratum 3: the longitudinal target has s_lon (not s) in its numerator.
        dq[b + F_LON] = v_ref / wh[k, W_SIGMA_X] * (s_lon * grip - f_lon)
        dq[b + F_LAT] = v_ref / wh[k, W_SIGMA_Y] * (s_lat * grip - f_lat)
        # Eq. 2, erratum 7: this wheel's own torque, radius and inertia.
        dq[b + OMEGA] = (torque[k] - wh[k, W_R_LOAD] * f_lon) / wh[k, W_INERTIA]
        fbx, fby = body_force(f_lon, f_lat, cos_d, sin_d)
        sum_x += fbx
        sum_y += fby
        # Erratum 1: moment of the body-frame force about the CG; the lateral tire force
        # enters the longitudinal lever arm with cos(delta) (the paper prints sin).
        yaw_moment += px * fby - py * fbx
    m = veh[V_MASS]
    ax = (sum_x - veh[V_DRAG] * vx * abs(vx)) / m  # eq. 1, erratum 9: drag on the body
    ay = sum_y / m
    dq[VX] = ax + r * vy
    dq[VY] = ay - r * vx
    dq[R] = yaw_moment / veh[V_IZZ]
    dq[PSI] = r  # erratum 8
    return ax, ay


@kernel
def rk4_step(q, work, torque, delta, fz, veh, wh, dt: float) -> None:
    """One classic RK4 step of ``q`` over ``dt`` [s], inputs held; ``work`` is (4, N_Q) scratch."""
    q0 = work[0]
    acc = work[1]
    stage = work[2]
    dq = work[3]
    for i in range(N_Q):
        q0[i] = q[i]
        stage[i] = q[i]
        acc[i] = 0.0
    for j in range(4):
        derivative(stage, dq, torque, delta, fz, veh, wh)
        w = RK4_WEIGHT[j]
        for i in range(N_Q):
            acc[i] += w * dq[i]
        if j < 3:
            h = RK4_NODE[j] * dt
            for i in range(N_Q):
                stage[i] = q0[i] + h * dq[i]
    h6 = dt / 6.0
    for i in range(N_Q):
        q[i] = q0[i] + h6 * acc[i]
