"""The ekf mode's measurement updates (step 2 of ``ecu.observer.ekf``) and their helpers.

``update`` is one sequential scalar update in the form P+ = P - K H P - P H' K' + s K K' (the
Joseph-equivalent form that stays right for the Schmidt gains used outside learning: the
offsets' gains are zero there, their covariance stays consistent). ``measure`` runs every
update of a cycle: the four wheel speeds (innovation-gated), the gyro, ax, ay (eq. 1 as a
measurement of the force sums) and the tire pseudo-measurements (the measurement models are
in ``ecu.observer.ekf``'s docstring). Views into ``x`` (``ekf_slots``), no allocation.
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_model import camber_heave, tilt_compensated, tire_of_state
from vecu.ecu.observer.ekf_params import P_K_AGE, learning_slot, noise_slot
from vecu.ecu.observer.ekf_slots import (
    A_FZ,
    A_NIS,
    A_NIS_NOW,
    A_NIS_TIRE,
    A_OUT,
    A_PITCH,
    A_REJ,
    A_ROLL,
    KBAX,
    KBAY,
    KBR,
    KFX,
    KFY,
    KR,
    KVX,
    KVY,
    KW,
    M_AX,
    M_AY,
    M_GYRO,
    M_WHEEL,
    XAUX,
    XK,
    XP,
    XV,
)
from vecu.ecu.observer.params import P_DRAG, P_M, P_RR

NK = S.NK
MAX_REJECT = 3  # wheel-speed samples rejected in a row at most (then it is a real change)
NIS_TAU = 0.5  # [s] low-pass of the normalised innovations (consistency, CONVERGED)

N_ABS = noise_slot("abs_sigma")
N_GYRO = noise_slot("gyro_sigma")
N_AX = noise_slot("ax_sigma")
N_AY = noise_slot("ay_sigma")
N_TXA = noise_slot("tire_x_abs")
N_TXR = noise_slot("tire_x_rel")
N_TYA = noise_slot("tire_y_abs")
N_TYR = noise_slot("tire_y_rel")
N_QW = noise_slot("q_wheel")
N_QV = noise_slot("q_speed")
N_QR = noise_slot("q_yaw_rate")
N_QFX = noise_slot("q_fx")
N_QFXR = noise_slot("q_fx_ramp")
N_QFY = noise_slot("q_fy")
N_QT = noise_slot("q_torque")
N_QTW = noise_slot("q_torque_wheel")
N_QDT = noise_slot("q_torque_rate")
N_QBR = noise_slot("q_gyro_offset")
N_QBAY = noise_slot("q_ay_offset")
N_QBAX = noise_slot("q_ax_offset")
N_GATE = noise_slot("gate")
L_DELTA = learning_slot("max_road_wheel_angle")
L_AY = learning_slot("max_ay")
L_R = learning_slot("max_yaw_rate")
L_AX = learning_slot("max_ax")
L_P0_BR = learning_slot("initial_gyro_offset_sigma")
L_P0_BAY = learning_slot("initial_ay_offset_sigma")
L_P0_BAX = learning_slot("initial_ax_offset_sigma")
L_AFTER = learning_slot("learnt_after")

# learning levels of ``update``
LEARN_NONE = 0
LEARN_ALL = 2


@kernel
def _vec(x, i: int):
    """Work vector i (0 base, 1 perturbed, 2 stepped, 3 H, 4 P H', 5 gain) as a view."""
    return x[XV + i * NK : XV + (i + 1) * NK]


@kernel
def _mat(x, start: int):
    return x[start : start + NK * NK].reshape((NK, NK))


@kernel
def update(xk, P, H, nu: float, rvar: float, gate: float, PH, K, learn: int) -> float:
    """One scalar measurement update; returns the NIS, or -NIS when the gate rejected it."""
    s = rvar
    for i in range(NK):
        acc = 0.0
        for j in range(NK):
            acc += P[i, j] * H[j]
        PH[i] = acc
        s += H[i] * acc
    if not (s > 0.0) or not math.isfinite(nu):
        return 0.0
    nis = nu * nu / s
    if gate > 0.0 and nis > gate * gate:
        return -nis
    for i in range(NK):
        K[i] = PH[i] / s
    if learn < LEARN_ALL:
        K[KBAX] = 0.0  # Schmidt: the offsets are consider states outside learning
        K[KBR] = 0.0
        K[KBAY] = 0.0
    for i in range(NK):
        xk[i] += K[i] * nu
    for i in range(NK):
        for j in range(NK):
            P[i, j] += -K[i] * PH[j] - PH[i] * K[j] + s * K[i] * K[j]
    return nis


@kernel
def _clear(v) -> None:
    for i in range(v.shape[0]):
        v[i] = 0.0


@kernel
def measure(x, u, p, learn: int, y) -> None:
    """Step 2: every measurement update of this cycle (module docstring)."""
    xk = x[XK : XK + NK]
    P = _mat(x, XP)
    aux = x[XAUX : XAUX + S.N_AUX]
    H, PH, K = _vec(x, 3), _vec(x, 4), _vec(x, 5)
    m = p[P_M]
    ax_c, ay_c = tilt_compensated(u[S.AX], u[S.AY], aux, p)
    roll, pitch = aux[A_ROLL], aux[A_PITCH]  # this cycle's, set by ekf_cycle's step 1
    a = 0.01 / NIS_TAU
    # inputs the integrity monitor found wrong are out of the filter (its substitutes in u are
    # for the other modes): bits 0..3 wheels, 4 gyro, 5 ax, 6 ay; 8..11 a wheel's spike
    # replaced by the monitor (ekf_slots.A_OUT)
    out = int(aux[A_OUT])
    for k in range(4):
        if (out >> k) & 1:
            y[S.GATED + k] = 0.0
            aux[A_REJ + k] = 0.0
            continue
        if (out >> (8 + k)) & 1:
            # the monitor replaced a spike: no measurement, and one more sample of a step that
            # may be real (else a step beyond both gates would be refused for ever: replaced
            # twice, gated once, round again)
            y[S.GATED + k] = 1.0
            aux[A_REJ + k] += 1.0
            continue
        _clear(H)
        H[KW + k] = 1.0
        z = u[S.OMEGA + k] + p[P_K_AGE] * (ax_c - xk[KBAX]) / p[P_RR + k]
        gate = p[N_GATE] if aux[A_REJ + k] < MAX_REJECT else 0.0
        if gate == 0.0 and aux[A_REJ + k] >= MAX_REJECT:
            # a real change: the wheel's state is opened by it, so that the filter follows
            # in one step instead of being gated again on the next sample
            nu = z - xk[KW + k]
            P[KW + k, KW + k] += nu * nu
        nis = update(xk, P, H, z - xk[KW + k], p[N_ABS] ** 2, gate, PH, K, learn)
        y[S.GATED + k] = 1.0 if nis < 0.0 else 0.0
        aux[A_REJ + k] = aux[A_REJ + k] + 1.0 if nis < 0.0 else 0.0
        aux[A_NIS + M_WHEEL + k] += a * (abs(nis) - aux[A_NIS + M_WHEEL + k])
    if not (out >> 4) & 1:
        _clear(H)
        tilt = math.cos(roll) * math.cos(pitch)
        H[KR] = tilt
        H[KBR] = 1.0
        nu = u[S.YAW_RATE] - (tilt * xk[KR] + xk[KBR])
        nis = update(xk, P, H, nu, p[N_GYRO] ** 2, 0.0, PH, K, learn)
        aux[A_NIS + M_GYRO] += a * (nis - aux[A_NIS + M_GYRO])
        aux[A_NIS_NOW] = nis
    for axis in range(2):
        if (out >> (5 + axis)) & 1:
            continue
        _clear(H)
        sf = 0.0
        for k in range(4):
            cd = math.cos(u[S.DELTA + k])
            sd = math.sin(u[S.DELTA + k])
            if axis == 0:
                H[KFX + k], H[KFY + k] = cd / m, -sd / m
                sf += xk[KFX + k] * cd - xk[KFY + k] * sd
            else:
                H[KFX + k], H[KFY + k] = sd / m, cd / m
                sf += xk[KFX + k] * sd + xk[KFY + k] * cd
        if axis == 0:
            drag = p[P_DRAG] * xk[KVX] * abs(xk[KVX])  # erratum 9: on the body
            H[KVX] = -2.0 * p[P_DRAG] * abs(xk[KVX]) / m
            H[KBAX] = 1.0
            nu = ax_c - ((sf - drag) / m + xk[KBAX])
            nis = update(xk, P, H, nu, p[N_AX] ** 2, 0.0, PH, K, learn)
            aux[A_NIS + M_AX] += a * (nis - aux[A_NIS + M_AX])
            aux[A_NIS_NOW + 1] = nis
        else:
            H[KBAY] = 1.0
            nu = ay_c - (sf / m + xk[KBAY])
            nis = update(xk, P, H, nu, p[N_AY] ** 2, 0.0, PH, K, learn)
            aux[A_NIS + M_AY] += a * (nis - aux[A_NIS + M_AY])
            aux[A_NIS_NOW + 2] = nis
    worst_tire = 0.0
    for k in range(4):
        fz = aux[A_FZ + k]
        cam = camber_heave(p, aux, k)
        for comp in range(2):
            f0x, f0y = tire_of_state(xk, p, k, u[S.DELTA :], fz, roll, cam)
            f0 = f0x if comp == 0 else f0y
            slot = (KFX if comp == 0 else KFY) + k
            _clear(H)
            H[slot] = 1.0
            for j in (KW + k, KVX, KVY, KR):
                h = 1e-5 * max(1.0, abs(xk[j]))
                old = xk[j]
                xk[j] = old + h
                g0, g1 = tire_of_state(xk, p, k, u[S.DELTA :], fz, roll, cam)
                xk[j] = old
                H[j] = -((g0 if comp == 0 else g1) - f0) / h
            a0, a1 = (p[N_TXA], p[N_TXR]) if comp == 0 else (p[N_TYA], p[N_TYR])
            sd_ = a0 + a1 * abs(f0)
            nis = update(xk, P, H, f0 - xk[slot], sd_ * sd_, 0.0, PH, K, learn)
            worst_tire = nis if nis > worst_tire else worst_tire
    # a speed the tires contradict (Vx knocked off by 3 m/s: slips of -15 %) shows here,
    # not in the wheel speeds, which the state still matches
    aux[A_NIS_TIRE] += a * (worst_tire - aux[A_NIS_TIRE])
