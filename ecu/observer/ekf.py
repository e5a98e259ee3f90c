"""The ekf mode: an extended Kalman filter over the vehicle model of ``ecu.observer.ekf_model``.

Beyond the paper (the paper mode stays as it is): the same vehicle, with the states a real car
needs (sensor offsets, torque ramps), a covariance (accuracy of every estimate, innovation
gating) and the measured yaw rate and accelerations used as measurements.
State k (``ekf_slots``): w_ij, Vx, Vy, r, Fx_ij, Fy_ij, T_ij, b_r, b_ay, b_ax, Tdot_ij.
Measured input u (``slots``): OMEGA (ABS), DELTA (from the steering-wheel angle), AX, AY,
YAW_RATE. One call of ``ekf_cycle`` per 10 ms ECU cycle, in this order:
  1. loads: Fz_ij from the load model on the tilt-compensated ax, ay (ekf_model); each
     torque moves with its load's rolling resistance (-f_rr R dFz_ij)
  2. updates (sequential scalar updates, P+ = P - K H P - P H' K' + s K K', the Joseph-
     equivalent form that stays right for the Schmidt gains of 3):
       wheel   z = w_m + age ax / R_r     h = w          (the ABS value is ``abs_age`` old;
                                                         predicted with the measured ax)
       gyro    z = r_m                    h = cos(roll) cos(pitch) r + b_r
       ax      z = ax_m + g sin(pitch)    h = (sum Fxb - F_drag) / M + b_ax   (eq. 1)
       ay      z = ay_m - g sin(roll)     h = sum Fyb / M + b_ay               (eq. 1)
       tire    z = 0                      h = F_ij - F0_ij(w, Vx, Vy, r)   for Fx and Fy
               (pseudo-measurement: sigma = tire_abs + tire_rel |F0|; H by differences)
     a wheel speed whose innovation exceeds ``gate`` sigma is rejected (a spike), up to
     ``MAX_REJECT`` cycles in a row (then it is a real change and is taken); a sample the
     integrity monitor replaced as a spike counts as rejected. An input the monitor found
     wrong (``ekf_slots.A_OUT``: a wheel, the gyro, ax, ay) is not measured; the cycle it is
     taken out, the covariance of the speeds, forces and torques is opened
     (``_open_after_take_out``): it fed the filter until it was found
  3. offsets are learnt only while driving straight and steady (road-wheel angle, ay, yaw
     rate and ax small) and while no input is out nor the steering's zero offset unknown
     (A_OUT): elsewhere they are Schmidt "consider" states (their gain is zero,
     their covariance stays consistent), because a tire model that is off in a turn would
     otherwise leak into them (measured: the gyro offset drifted by 2.5e-3 rad/s in a turn)
  4. suspension filters advance; predict: the mean with ten 1 ms Euler steps, Phi by
     differences of that same map, P = Phi P Phi' + Q dt, Q with the brake and drive patterns
     of the torques (an axle's two wheels share brake pressure and an open differential, the
     brake balance and drive split are fixed: their torques move together; ``q_torque_wheel``
     is what one wheel can do alone); Fx's random walk q_fx + q_fx_ramp (Tdot / R)^2: small
     while the torque is steady (wheel-speed noise moves Fx^ then), large while it ramps
  5. yaw angle: the gyro integrated (offset and tilt removed), not r^: a model error in r^
     would otherwise integrate into psi (0.6 deg over 4 s in an accelerating turn)
  6. outputs into the shared slots (W, VX, ..., T of ``slots``) and y (FZ, SIDESLIP, SD_*,
     OFS_*, GATED, QUALITY, CONVERGED), for the estimate instant t + 10 ms: the states are
     predicted to it; Fy gets the tire model's change over the cycle (``STEER_LEAD``); the
     load model is fitted one cycle ahead (``tools.identify.loads.LEAD``)
Everything runs on views of ``x`` (no allocation); a non-finite or runaway state re-initialises
the filter from the measurements (counted in A_RESETS; the offsets it learnt, the yaw angle and
the body filters are kept: ``ekf_start``). The fixed constants here and in ``ekf_update``,
``ekf_start`` and the quality's SD limits: their derivations in docs/EKF_CONSTANTS.md.
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_model import (
    body_accels,
    body_tilt,
    camber_heave,
    suspension_step,
    tire_of_state,
    wheel_load_dynamic,
)
from vecu.ecu.observer.ekf_params import (
    P_K_RRA,
    P_KT_PEAK_X,
    P_KT_PEAK_Y,
)
from vecu.ecu.observer.ekf_predict import predict
from vecu.ecu.observer.ekf_slots import (
    A_CONV_T,
    A_DP,
    A_F0,
    A_F0_SET,
    A_FZ,
    A_FZ_T,
    A_LEARN_T,
    A_NIS,
    A_NIS_TIRE,
    A_OUT,
    A_OUT_PREV,
    A_PITCH,
    A_PSI,
    A_RESETS,
    A_ROLL,
    A_STARTED,
    KBAX,
    KBAY,
    KBR,
    KFX,
    KFY,
    KR,
    KT,
    KVX,
    KVY,
    KW,
    XAUX,
    XK,
    XP,
)
from vecu.ecu.observer.ekf_start import ekf_init
from vecu.ecu.observer.ekf_update import (
    L_AFTER,
    L_AX,
    L_AY,
    L_DELTA,
    L_R,
    LEARN_ALL,
    LEARN_NONE,
    _mat,
    _vec,
    measure,
)
from vecu.ecu.observer.params import P_CONV_TIME, P_V_LOW
from vecu.ecu.observer.sigma import stated_sigma

NK = S.NK
NIS_CONVERGED = 4.0  # [-] low-passed NIS of every measurement below: the filter is consistent
V_MAX = 150.0  # [m/s] beyond: a runaway state, re-initialise
F_MAX, T_MAX = 1.0e5, 5.0e4  # [N], [N m]
USAGE_PEAK = 0.9  # [-] a tire using this share of its friction peak is flagged Q_PAST_PEAK
# [cycles] the lateral forces are sent for the estimate instant (t + 10 ms, step 6): the tire
# model at the predicted slips and at the road-wheel angle extrapolated by its last change
# over STEER_LEAD cycles (the filter's own lag is in it too). Chosen on the training set
# (step_steer, calibration_drive, vehicles 1 and 2): Fy relative RMS 0.025 -> 0.016-0.020;
# 1 cycle gave 0.019-0.022; a plain extrapolation of Fy by its own rate made it worse.
STEER_LEAD = 2.0


# [N, N m, m/s, rad/s] standard deviations added to the covariance when an input is taken out
OPEN_F, OPEN_T, OPEN_V, OPEN_R = 800.0, 250.0, 0.3, 0.02


@kernel
def _open_after_take_out(x) -> None:
    P = _mat(x, XP)
    for k in range(4):
        P[KFX + k, KFX + k] += OPEN_F * OPEN_F
        P[KFY + k, KFY + k] += OPEN_F * OPEN_F
        P[KT + k, KT + k] += OPEN_T * OPEN_T
    P[KVX, KVX] += OPEN_V * OPEN_V
    P[KVY, KVY] += OPEN_V * OPEN_V
    P[KR, KR] += OPEN_R * OPEN_R


@kernel
def _healthy(x) -> bool:
    """False for a non-finite or runaway state or covariance (then the filter restarts)."""
    xk = x[XK : XK + NK]
    for i in range(NK):
        if not math.isfinite(xk[i]):
            return False
    if abs(xk[KVX]) > V_MAX or abs(xk[KVY]) > V_MAX:
        return False
    for k in range(4):
        if abs(xk[KFX + k]) > F_MAX or abs(xk[KFY + k]) > F_MAX or abs(xk[KT + k]) > T_MAX:
            return False
    P = _mat(x, XP)
    for i in range(NK):  # noqa: SIM110 (numba: a plain loop)
        if not (P[i, i] >= 0.0) or not math.isfinite(P[i, i]):
            return False
    return True


@kernel
def _publish(x, u, p, y, dtc: float) -> None:
    """Step 6: the estimates into the shared slots and y."""
    xk = x[XK : XK + NK]
    P = _mat(x, XP)
    aux = x[XAUX : XAUX + S.N_AUX]
    for k in range(4):
        x[S.W + k] = xk[KW + k]
        x[S.T + k] = xk[KT + k]
        y[S.SD_FX + k] = math.sqrt(max(P[KFX + k, KFX + k], 0.0))
        y[S.SD_FY + k] = math.sqrt(max(P[KFY + k, KFY + k], 0.0))
        y[S.SD_T + k] = math.sqrt(max(P[KT + k, KT + k], 0.0))
    x[S.VX], x[S.VY], x[S.R] = xk[KVX], xk[KVY], xk[KR]
    x[S.PSI] = aux[A_PSI]
    y[S.SD_VX] = math.sqrt(max(P[KVX, KVX], 0.0))
    y[S.SD_VY] = math.sqrt(max(P[KVY, KVY], 0.0))
    y[S.SD_R] = math.sqrt(max(P[KR, KR], 0.0))
    y[S.OFS_YAW_RATE], y[S.OFS_AY], y[S.OFS_AX] = xk[KBR], xk[KBAY], xk[KBAX]
    y[S.OFS_LEARNT] = 1.0 if aux[A_LEARN_T] >= p[L_AFTER] else 0.0
    # loads at the end of the cycle (the filters have advanced), for the estimates' instant
    ax_c, ay_c = body_accels(u, aux, xk, p)
    observable = abs(xk[KVX]) >= p[P_V_LOW]
    roll, _ = body_tilt(aux, p)
    d_lead = _vec(x, 0)  # road-wheel angles at the estimate instant (work vector, free here)
    for k in range(4):
        d_lead[k] = u[S.DELTA + k]
        if aux[A_F0_SET] != 0.0:
            d_lead[k] += STEER_LEAD * (u[S.DELTA + k] - aux[A_DP + k])
    for k in range(4):  # all four first: an axle's camber thrust takes both its loads
        fz = wheel_load_dynamic(p, aux, k, ax_c, ay_c)
        y[S.FZ + k] = fz
        aux[A_FZ + k] = fz  # (the loads of the next cycle's instant, step 1)
    for k in range(4):
        fz = aux[A_FZ + k]
        # Fy is a random walk in the prediction: what the tire model says changed over the
        # cycle (predicted slips, the lead steering angle, the instant's load) is added to
        # it (STEER_LEAD). Fx is not: its tire-model change is mostly wheel-speed noise
        # (measured: Fx relative RMS 0.067 -> 0.110 in a braking turn).
        x[S.FX + k] = xk[KFX + k]
        x[S.FY + k] = xk[KFY + k]
        if aux[A_F0_SET] != 0.0:  # (not right after a re-initialisation)
            _, f0y = tire_of_state(xk, p, k, d_lead, fz, roll, camber_heave(p, aux, k))
            x[S.FY + k] += f0y - aux[A_F0 + k]
        aux[A_DP + k] = u[S.DELTA + k]
        # friction use of the tire model's peaks: near the peak the slip-force map is flat
        # and the tire pseudo-measurement carries little; flagged like the paper's Q_PAST_PEAK
        q = S.Q_OK
        if fz > 0.0:
            ux = xk[KFX + k] / (p[P_KT_PEAK_X] * fz)
            uy = xk[KFY + k] / (p[P_KT_PEAK_Y] * fz)
            if ux * ux + uy * uy > USAGE_PEAK * USAGE_PEAK:
                q = S.Q_PAST_PEAK
        if not observable:
            q = S.Q_NOT_OBSERVABLE
        y[S.QUALITY + k] = q
    y[S.SIDESLIP] = math.atan2(xk[KVY], xk[KVX])
    consistent = observable and aux[A_NIS_TIRE] <= NIS_CONVERGED
    for i in range(7):
        if aux[A_NIS + i] > NIS_CONVERGED:
            consistent = False
    aux[A_CONV_T] = aux[A_CONV_T] + dtc if consistent else 0.0
    if aux[A_CONV_T] > 1.0e6:
        aux[A_CONV_T] = 1.0e6
    y[S.CONVERGED] = 1.0 if aux[A_CONV_T] >= p[P_CONV_TIME] else 0.0
    e_max = 0.0
    for k in range(4):
        e = abs(u[S.OMEGA + k] - xk[KW + k])
        e_max = e if e > e_max else e_max
    y[S.INNOV] = e_max
    stated_sigma(x, y)


@kernel
def ekf_cycle(x, u, p, y, coast: bool) -> None:
    """One 10 ms cycle of the ekf mode (module docstring); ``coast``: predict only.

    x: observer state (slots), u: measured input of this cycle (OMEGA, DELTA, AX, AY,
    YAW_RATE; during ``coast`` the last valid one), p: parameters with the [estimator] block.
    """
    dtc = 0.01
    aux = x[XAUX : XAUX + S.N_AUX]
    xk = x[XK : XK + NK]
    finite = True
    for i in range(S.N_U):
        if not math.isfinite(u[i]):
            finite = False
    if aux[A_STARTED] == 0.0 or not _healthy(x):
        if not finite:
            return
        if aux[A_STARTED] != 0.0:
            aux[A_RESETS] += 1.0
        ekf_init(x, u, p)
    # 1. loads of this instant: what the previous cycle sent for it (the load model predicts
    # one cycle ahead, tools.identify.loads.LEAD); right after a (re)start, the model now
    ax_c, ay_c = body_accels(u, aux, xk, p)
    if aux[A_F0_SET] == 0.0:
        for k in range(4):
            aux[A_FZ + k] = wheel_load_dynamic(p, aux, k, ax_c, ay_c)
    # rolling resistance: each wheel's torque moves with its own load (-f_rr R Fz), outside
    # the brake and drive patterns (right after a (re)start: T = -f_rr R Fz, free rolling)
    for k in range(4):
        xk[KT + k] -= p[P_K_RRA] * (aux[A_FZ + k] - aux[A_FZ_T + k])
        aux[A_FZ_T + k] = aux[A_FZ + k]
    roll, pitch = body_tilt(aux, p)
    aux[A_ROLL], aux[A_PITCH] = roll, pitch
    # 3. learning condition: straight and steady
    straight = (
        abs(u[S.DELTA]) < p[L_DELTA]
        and abs(u[S.AY] - xk[KBAY]) < p[L_AY]
        and abs(u[S.YAW_RATE] - xk[KBR]) < p[L_R]
        and abs(u[S.AX] - xk[KBAX]) < p[L_AX]
    )
    # (nothing is learnt while the integrity monitor has an input out of the filter)
    learn = LEARN_ALL if (straight and not coast and aux[A_OUT] == 0.0) else LEARN_NONE
    if learn == LEARN_ALL:
        aux[A_LEARN_T] += dtc
    # an input just taken out had its say until then: what it pulled the states to is opened
    # (measured: a rear axle 3 % off for 0.14 s left the front Fx 700 N off, relaxing over 1 s)
    new_out = int(aux[A_OUT]) & ~int(aux[A_OUT_PREV]) & 0x7F  # (inputs out: bits 0..6)
    aux[A_OUT_PREV] = aux[A_OUT]
    if new_out != 0:
        _open_after_take_out(x)
    # 2. measurements
    if finite and not coast:
        measure(x, u, p, learn, y)
    else:
        for k in range(4):
            y[S.GATED + k] = 0.0
    # 4. suspension filters on the kinematic accelerations, then the prediction
    for k in range(4):  # the base of Fy's extrapolation to the estimate instant (step 6)
        cam = camber_heave(p, aux, k)
        aux[A_F0 + k] = tire_of_state(xk, p, k, u[S.DELTA :], aux[A_FZ + k], roll, cam)[1]
    aux[A_F0_SET] = 1.0
    suspension_step(aux, ax_c, ay_c, p, 0.001, 10)
    r0 = xk[KR]
    predict(x, u, p)  # (``ekf_predict``)
    # 5. yaw angle from the gyro, half a step of the model's yaw acceleration
    tilt = math.cos(roll) * math.cos(pitch)
    r_gyro = (u[S.YAW_RATE] - xk[KBR]) / tilt
    aux[A_PSI] += dtc * (r_gyro + 0.5 * (xk[KR] - r0))
    if not _healthy(x):
        aux[A_RESETS] += 1.0
        ekf_init(x, u, p)
    _publish(x, u, p, y, dtc)
