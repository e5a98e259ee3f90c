"""The CommonRoad multi-body vehicle model as compiled kernels (the right-hand side and the tires).

Source: M. Althoff, G. Würsching, "CommonRoad: Vehicle Models", 2020, multi-body model (the DOT
model), as published in ``commonroad-vehicle-models`` 3.0 (``vehiclemodels.vehicle_dynamics_mb``
with ``vehiclemodels.utils.tire_model``), which is the reference the tests check this against
(``tests/plant_models/test_mb_compiled.py``). The equations are restated here term by term in the
package's floating-point order, so that both give the same numbers, not just close ones.

Frame: the package's SAE frame (x forward, y right, z down; yaw, steering and lateral
quantities positive to the right; pitch positive nose up); ``plant.models.mb_compiled``
converts to ISO 8855 at its boundary. Wheels k = 0..3 are LF, RF, LR, RR (= FL FR RL RR);
``axle = k // 2``, side ``s = +1`` left, ``-1`` right.

State ``x`` (29 slots, the package's order; 0-based = CommonRoad's numbering minus one):
    X_POS, Y_POS   [m]      CG position, ground frame
    DELTA          [rad]    front road-wheel angle
    VX, VY         [m/s]    CG velocity, body frame (VY: the sprung mass's)
    YAW, YAW_RATE  [rad], [rad/s]
    ROLL, ROLL_RATE, PITCH, PITCH_RATE   [rad], [rad/s]  sprung mass
    Z, VZ          [m], [m/s]  sprung-mass heave
    unsprung axle block ``UNSPRUNG + N_U axle``: U_ROLL [rad], U_ROLL_RATE [rad/s], U_VY [m/s],
                   U_Z [m] (height: tire deflection), U_VZ [m/s]
    OMEGA + k      [rad/s]  wheel spin (>= 0: negative spin is forbidden, clamped to 0)
    DY_F, DY_R     [m]      lateral deflection of the compliant joints
Input: none here (``deriv`` is the input-free right-hand side: steering velocity 0 and the
package's acceleration input 0); ``plant.models.mb_compiled`` adds the steering velocity and the
per-wheel torques. Parameters: the ``P_*`` vector of ``plant.models.mb_params``.

Equations (per wheel k unless said; ``c``, ``s`` of ``delta``):
    load        Fz = (z_u + R (cos phi_u - 1) - s T/2 sin phi_u) K_zt
    speed       u_w = (vx + s T/2 r) c + (vy + a r) sin(delta) (front), vx + s T/2 r (rear), >= 0
    slip        kappa = 1 - R omega / u_w;  alpha = atan((vy + l r - phi_u' (R - z_u))
                / (vx + s T/2 r)) - delta (front only), l = a | -b
    travel      z_S = (h_s - R + z_u - z) / cos phi - h_s + R + l theta + s (phi - phi_u) T/2
    camber      gamma = phi + s (D z_S + E z_S^2)
    tires       pure-slip Magic Formula Fx0(kappa, gamma, Fz), Fy0, mu_y(alpha, gamma, Fz), then
                the combined-slip weighting Fx(kappa, alpha, Fx0), Fy(kappa, alpha, gamma, mu_y,
                Fz, Fy0) (``mf_*`` below; the package's traits kept: Fx's vertical shift inside
                the sine, Fy's shifts switched by sign(gamma), so Fy steps when gamma crosses 0)
    suspension  F_S = F_static - z_S K_s - z_S' K_sd + s (phi - phi_u) K_ts / T
    joint       F_RA = d K_ras + d' K_rad, d = dz sin phi - dy cos phi - (h_ra - R) sin(phi - phi_u)
    body        m (vx' - r vy) = sum X; I_z r' and I_Phi phi'' from sum N and sum L (the I_xz
                coupling); I_y theta'' = sum M; m_s (vy' + r vx) = sum Y_s; m_s (g - z'') = sum Z_s
    unsprung    I_u phi_u'' = sum L_u; m_u (vy_u' + r vx) = sum Y_u; m_u (g - z_u'') = sum Z_u
    wheels      I_w omega' = -R Fx (the package's torque input is 0 here)
    joints      dy' = vy + l r - vy_u
Below ``KINEMATIC_SPEED`` the package switches the planar part to its kinematic single-track
model (slips and slip angles 0); kept, although the plant stops above it (``MIN_SPEED``).
Range: a zero wheel-frame speed or slip-angle denominator is where the package raises
``ZeroDivisionError``; here ``tire_forces``/``deriv`` return False (no exception in a kernel).
All kernels are allocation-free (scalars and the caller's arrays).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.plant.models import mb_params as P
from vecu.plant.models.mb_params import G

# ---- state x ----------------------------------------------------------------------------------
X_POS = 0  # [m]
Y_POS = 1  # [m]
DELTA = 2  # [rad] front road-wheel angle
VX = 3  # [m/s]
YAW = 4  # [rad]
YAW_RATE = 5  # [rad/s]
ROLL = 6  # [rad]
ROLL_RATE = 7  # [rad/s]
PITCH = 8  # [rad]
PITCH_RATE = 9  # [rad/s]
VY = 10  # [m/s]
Z = 11  # [m]
VZ = 12  # [m/s]
UNSPRUNG = 13  # first unsprung block (front; rear at UNSPRUNG + N_U)
U_ROLL = 0  # [rad]
U_ROLL_RATE = 1  # [rad/s]
U_VY = 2  # [m/s]
U_Z = 3  # [m]
U_VZ = 4  # [m/s]
N_U = 5
OMEGA = 23  # [rad/s] 4 wheel spins LF RF LR RR
DY_F = 27  # [m]
DY_R = 28  # [m]
N_X = 29

# ---- work w: per-wheel results of ``tire_forces`` (4 slots each) ---------------------------------
W_FZ = 0  # [N] vertical load
W_FX = 4  # [N] longitudinal tire force, wheel frame (SAE)
W_FY = 8  # [N] lateral tire force, wheel frame (SAE: right positive)
W_ZS = 12  # [m] suspension travel z_S
N_W = 16

KINEMATIC_SPEED = 0.1  # [m/s] the package's switch to its kinematic model


@kernel
def square(v: float, p) -> float:
    """v^2 as the package's ``v**2``: CPython's float power calls libm ``pow``, which differs
    from ``v * v`` in the last bit for ~0.1 % of arguments; with the exponent read from ``p``
    LLVM cannot rewrite ``pow(v, 2)`` into ``v * v``, so both paths agree bit for bit (~20 ns)."""
    return math.pow(v, p[P.P_TWO])


# ---- Magic Formula (the package's tire_model, turn slip neglected, all lambda = 1) --------------
@kernel
def _shape(b: float, c: float, e: float, u: float) -> float:
    """C atan(B u - E (B u - atan(B u))): the Magic Formula's angle."""
    bu = b * u
    return c * math.atan(bu - e * (bu - math.atan(bu)))


@kernel
def mf_longitudinal(kappa: float, gamma2: float, fz: float, p) -> float:
    """Pure-slip Fx0 [N] (``gamma2`` = camber^2); the package's slip sign flip, its vertical
    shift inside the sine."""
    k = -kappa + p[P.P_PHX1]
    d = p[P.P_PDX1] * (1 - p[P.P_PDX3] * gamma2) * fz
    b = fz * p[P.P_PKX1] / (p[P.P_PCX1] * d)
    return d * math.sin(_shape(b, p[P.P_PCX1], p[P.P_PEX1], k) + fz * p[P.P_PVX1])


@kernel
def mf_lateral(alpha: float, gamma: float, gamma2: float, fz: float, p):
    """Pure-slip (Fy0 [N], mu_y [-]); the camber shifts are switched by sign(gamma)."""
    sg = 1.0 if gamma > 0.0 else (-1.0 if gamma < 0.0 else 0.0)
    s_h = sg * (p[P.P_PHY1] + p[P.P_PHY3] * abs(gamma))
    s_v = sg * fz * (p[P.P_PVY1] + p[P.P_PVY3] * abs(gamma))
    mu = p[P.P_PDY1] * (1 - p[P.P_PDY3] * gamma2)
    d = mu * fz
    b = fz * p[P.P_PKY1] / (p[P.P_PCY1] * d)
    return d * math.sin(_shape(b, p[P.P_PCY1], p[P.P_PEY1], alpha + s_h)) + s_v, mu


@kernel
def mf_longitudinal_comb(kappa: float, alpha: float, f0x: float, p) -> float:
    """Combined-slip Fx [N]: Fx0 weighted by the slip angle."""
    s_h = p[P.P_RHX1]
    b = p[P.P_RBX1] * math.cos(math.atan(p[P.P_RBX2] * kappa))
    c, e = p[P.P_RCX1], p[P.P_REX1]
    d = f0x / math.cos(_shape(b, c, e, s_h))
    return d * math.cos(_shape(b, c, e, alpha + s_h))


@kernel
def mf_lateral_comb(kappa, alpha, gamma, mu_y, fz, f0y, p) -> float:
    """Combined-slip Fy [N]: Fy0 weighted by the slip, plus the slip-induced side force."""
    s_h = p[P.P_RHY1]
    b = p[P.P_RBY1] * math.cos(math.atan(p[P.P_RBY2] * (alpha - p[P.P_RBY3])))
    c, e = p[P.P_RCY1], p[P.P_REY1]
    d = f0y / math.cos(_shape(b, c, e, s_h))
    d_v = mu_y * fz * (p[P.P_RVY1] + p[P.P_RVY3] * gamma) * math.cos(math.atan(p[P.P_RVY4] * alpha))
    s_v = d_v * math.sin(p[P.P_RVY5] * math.atan(p[P.P_RVY6] * kappa))
    return d * math.cos(_shape(b, c, e, kappa + s_h)) + s_v


# ---- wheels --------------------------------------------------------------------------------------
@kernel
def tire_forces(x, p, w) -> bool:
    """Fill ``w`` (``W_*``: Fz, Fx, Fy, z_S per wheel) from state ``x``; False where the package
    would divide by zero (a wheel-frame speed or slip-angle denominator at 0: spin or stop).

    The forces the model uses (``plant.models.mb_tires`` for the package path gives the same;
    below ``KINEMATIC_SPEED`` it reports 0 where these are the zero-slip forces; the plant stops
    at ``MIN_SPEED``, far above)."""
    vx, r, rw = x[VX], x[YAW_RATE], p[P.P_R_W]
    cd, sd = math.cos(x[DELTA]), math.sin(x[DELTA])
    kinematic = abs(vx) < KINEMATIC_SPEED
    ok = True
    for k in range(4):
        axle = k // 2
        side = 1.0 if k % 2 == 0 else -1.0
        u = UNSPRUNG + N_U * axle
        roll_u, z_u = x[u + U_ROLL], x[u + U_Z]
        half, lever = p[P.P_HALF_T + axle], p[P.P_LEVER + axle]
        fz = (z_u + rw * (math.cos(roll_u) - 1) - side * half * math.sin(roll_u)) * p[P.P_K_ZT]
        den = vx + side * half * r  # also the slip angle's denominator
        u_w = den * cd + (x[VY] + lever * r) * sd if axle == 0 else den
        if u_w < 0.0:  # negative wheel spin forbidden (the package's rule)
            u_w = 0.0
        kappa = 0.0
        alpha = 0.0
        if not kinematic:
            if u_w == 0.0 or den == 0.0:
                ok = False
            kappa = 1 - rw * x[OMEGA + k] / u_w
            alpha = math.atan((x[VY] + lever * r - x[u + U_ROLL_RATE] * (rw - z_u)) / den)
            if axle == 0:
                alpha = alpha - x[DELTA]
        zs = (
            (p[P.P_HS_RW] + z_u - x[Z]) / math.cos(x[ROLL])
            - p[P.P_H_S]
            + rw
            + lever * x[PITCH]
            + side * 0.5 * (x[ROLL] - roll_u) * p[P.P_T + axle]
        )
        gamma = x[ROLL] + side * p[P.P_D + axle] * zs
        if p[P.P_E + axle] != 0.0:  # 0 in sets 1-3; + 0 * z_S^2 would change nothing
            gamma = gamma + side * p[P.P_E + axle] * square(zs, p)
        gamma2 = square(gamma, p)
        f0x = mf_longitudinal(kappa, gamma2, fz, p)
        f0y, mu_y = mf_lateral(alpha, gamma, gamma2, fz, p)
        w[W_FZ + k] = fz
        w[W_ZS + k] = zs
        w[W_FX + k] = mf_longitudinal_comb(kappa, alpha, f0x, p)
        w[W_FY + k] = mf_lateral_comb(kappa, alpha, gamma, mu_y, fz, f0y, p)
    return ok


@kernel
def _spring_force(x, p, k: int, zs: float) -> float:
    """Suspension force F_S [N] of wheel k (spring, damper, auxiliary roll torsion)."""
    axle = k // 2
    side = 1.0 if k % 2 == 0 else -1.0
    u = UNSPRUNG + N_U * axle
    t = p[P.P_T + axle]
    dzs = (
        x[u + U_VZ]
        - x[VZ]
        + p[P.P_LEVER + axle] * x[PITCH_RATE]
        + side * 0.5 * (x[ROLL_RATE] - x[u + U_ROLL_RATE]) * t
    )
    return (
        p[P.P_F_STATIC + axle]
        - zs * p[P.P_K_S + axle]
        - dzs * p[P.P_K_SD + axle]
        + side * (x[ROLL] - x[u + U_ROLL]) * p[P.P_K_TS + axle] / t
    )


@kernel
def _joint_force(x, p, axle: int) -> float:
    """Lateral force F_RA [N] of the compliant pin joint of ``axle`` (spring and damper)."""
    u = UNSPRUNG + N_U * axle
    s6, c6 = math.sin(x[ROLL]), math.cos(x[ROLL])
    hra = p[P.P_HRA_RW + axle]
    dz = p[P.P_HS_RW] + x[u + U_Z] - x[Z]
    dphi = x[ROLL] - x[u + U_ROLL]
    dy = x[DY_F + axle]
    ddy = x[VY] + p[P.P_LEVER + axle] * x[YAW_RATE] - x[u + U_VY]
    d = dz * s6 - dy * c6 - hra * math.sin(dphi)
    dd = (
        (dz * c6 + dy * s6) * x[ROLL_RATE]
        + (x[u + U_VZ] - x[VZ]) * s6
        - ddy * c6
        - hra * math.cos(dphi) * (x[ROLL_RATE] - x[u + U_ROLL_RATE])
    )
    return d * p[P.P_K_RAS] + dd * p[P.P_K_RAD]


# ---- right-hand side -----------------------------------------------------------------------------
@kernel
def deriv(x, p, w, f) -> bool:
    """Input-free dx/dt of the multi-body model into ``f``; tire results into ``w``.

    As the package does, a negative wheel spin in ``x`` is set to 0 (in place) with a zero
    derivative. Returns False where the package would raise ``ZeroDivisionError``.
    """
    ok = tire_forces(x, p, w)
    fz0, fz1, fz2, fz3 = w[W_FZ], w[W_FZ + 1], w[W_FZ + 2], w[W_FZ + 3]
    fx0, fx1, fx2, fx3 = w[W_FX], w[W_FX + 1], w[W_FX + 2], w[W_FX + 3]
    fy0, fy1, fy2, fy3 = w[W_FY], w[W_FY + 1], w[W_FY + 2], w[W_FY + 3]
    fs0 = _spring_force(x, p, 0, w[W_ZS])
    fs1 = _spring_force(x, p, 1, w[W_ZS + 1])
    fs2 = _spring_force(x, p, 2, w[W_ZS + 2])
    fs3 = _spring_force(x, p, 3, w[W_ZS + 3])
    fra_f, fra_r = _joint_force(x, p, 0), _joint_force(x, p, 1)
    a, b, rw, h_s = p[P.P_A], p[P.P_B], p[P.P_R_W], p[P.P_H_S]
    t_f, t_r, hra_f, hra_r = p[P.P_T], p[P.P_T + 1], p[P.P_HRA_RW], p[P.P_HRA_RW + 1]
    k_lt = p[P.P_K_LT]
    cd, sd = math.cos(x[DELTA]), math.sin(x[DELTA])
    c6, s6 = math.cos(x[ROLL]), math.sin(x[ROLL])
    vx, vy, r, z = x[VX], x[VY], x[YAW_RATE], x[Z]
    rf, zf = UNSPRUNG + U_ROLL, UNSPRUNG + U_Z
    rr, zr = UNSPRUNG + N_U + U_ROLL, UNSPRUNG + N_U + U_Z
    # sprung mass: forces and moments (SAE)
    sum_x = fx2 + fx3 + (fx0 + fx1) * cd - (fy0 + fy1) * sd
    sum_n = (
        (fy0 + fy1) * a * cd
        + (fx0 + fx1) * a * sd
        + (fy1 - fy0) * 0.5 * t_f * sd
        + (fx0 - fx1) * 0.5 * t_f * cd
        + (fx2 - fx3) * 0.5 * t_r
        - (fy2 + fy3) * b
    )
    sum_y_s = (fra_f + fra_r) * c6 + (fs0 + fs2 + fs1 + fs3) * s6
    sum_l = (
        0.5 * fs0 * t_f
        + 0.5 * fs2 * t_r
        - 0.5 * fs1 * t_f
        - 0.5 * fs3 * t_r
        - fra_f / c6 * (h_s - z - rw + x[zf] - hra_f * math.cos(x[rf]))
        - fra_r / c6 * (h_s - z - rw + x[zr] - hra_r * math.cos(x[rr]))
    )
    sum_z_s = (fs0 + fs2 + fs1 + fs3) * c6 - (fra_f + fra_r) * s6
    sum_m_s = (
        a * (fs0 + fs1)
        - b * (fs2 + fs3)
        + ((fx0 + fx1) * cd - (fy0 + fy1) * sd + fx2 + fx3) * (h_s - z)
    )
    # unsprung masses
    s_f, c_f, s_r, c_r = math.sin(x[rf]), math.cos(x[rf]), math.sin(x[rr]), math.cos(x[rr])
    sum_l_uf = (
        0.5 * fs1 * t_f
        - 0.5 * fs0 * t_f
        - fra_f * hra_f
        + fz0 * (rw * s_f + 0.5 * t_f * c_f - k_lt * fy0)
        - fz1 * (-rw * s_f + 0.5 * t_f * c_f + k_lt * fy1)
        - ((fy0 + fy1) * cd + (fx0 + fx1) * sd) * (rw - x[zf])
    )
    sum_l_ur = (
        0.5 * fs3 * t_r
        - 0.5 * fs2 * t_r
        - fra_r * hra_r
        + fz2 * (rw * s_r + 0.5 * t_r * c_r - k_lt * fy2)
        - fz3 * (-rw * s_r + 0.5 * t_r * c_r + k_lt * fy3)
        - (fy2 + fy3) * (rw - x[zr])
    )
    sum_z_uf = fz0 + fz1 + fra_f * s6 - (fs0 + fs1) * c6
    sum_z_ur = fz2 + fz3 + fra_r * s6 - (fs2 + fs3) * c6
    sum_y_uf = (fy0 + fy1) * cd + (fx0 + fx1) * sd - fra_f * c6 - (fs0 + fs1) * s6
    sum_y_ur = (fy2 + fy3) - fra_r * c6 - (fs2 + fs3) * s6
    # planar motion (the package's kinematic single-track model below KINEMATIC_SPEED)
    if abs(vx) < KINEMATIC_SPEED:
        lwb = p[P.P_LWB]
        beta = math.atan(math.tan(x[DELTA]) * b / lwb)
        f[X_POS] = vx * math.cos(beta + x[YAW])
        f[Y_POS] = vx * math.sin(beta + x[YAW])
        f[VX] = 0.0  # the (zero) acceleration input
        f[YAW] = vx * math.cos(beta) * math.tan(x[DELTA]) / lwb
        f[YAW_RATE] = 0.0  # from the (zero) steering velocity and acceleration inputs
    else:
        beta = math.atan(vy / vx)
        vel = math.sqrt(square(vx, p) + square(vy, p))
        f[X_POS] = math.cos(beta + x[YAW]) * vel
        f[Y_POS] = math.sin(beta + x[YAW]) * vel
        f[VX] = p[P.P_INV_M] * sum_x + r * vy
        f[YAW] = r
        f[YAW_RATE] = p[P.P_C_YAW] * (sum_n + p[P.P_C_YAW_XZ] * sum_l)
    f[DELTA] = 0.0  # the steering velocity: an input (plant.models.mb_compiled)
    # remaining sprung-mass dynamics
    f[ROLL] = x[ROLL_RATE]
    f[ROLL_RATE] = p[P.P_C_ROLL] * (p[P.P_C_ROLL_XZ] * sum_n + sum_l)
    f[PITCH] = x[PITCH_RATE]
    f[PITCH_RATE] = p[P.P_INV_I_Y_S] * sum_m_s
    f[VY] = p[P.P_INV_M_S] * sum_y_s - r * vx
    f[Z] = x[VZ]
    f[VZ] = G - p[P.P_INV_M_S] * sum_z_s
    for axle in range(2):
        u = UNSPRUNG + N_U * axle
        front = axle == 0
        f[u + U_ROLL] = x[u + U_ROLL_RATE]
        f[u + U_ROLL_RATE] = p[P.P_INV_I_U + axle] * (sum_l_uf if front else sum_l_ur)
        f[u + U_VY] = p[P.P_INV_M_U + axle] * (sum_y_uf if front else sum_y_ur) - r * vx
        f[u + U_Z] = x[u + U_VZ]
        f[u + U_VZ] = G - p[P.P_INV_M_U + axle] * (sum_z_uf if front else sum_z_ur)
        f[DY_F + axle] = vy + p[P.P_LEVER + axle] * r - x[u + U_VY]
    for k in range(4):
        f[OMEGA + k] = p[P.P_INV_I_Y_W] * (-rw * w[W_FX + k])
        if x[OMEGA + k] < 0.0:  # negative wheel spin forbidden (the package's rule, in place)
            x[OMEGA + k] = 0.0
            f[OMEGA + k] = 0.0
    return ok
