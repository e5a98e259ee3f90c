"""Start, restart and freeze of the ekf mode's filter (``ecu.observer.ekf``).

``ekf_init``: the state from the measured wheel speeds, the covariance of a filter that knows
nothing yet (torques in the brake and drive patterns), and what goes on through a restart:
the learnt offsets, the yaw angle (the gyro's integral) and the body filters (roll, pitch and
heave are the car's, not the filter's). ``ekf_freeze``: a cycle with the filter frozen by the
ECU (inputs invalid beyond its coasting, ``ecu.runtime.cycle``) while the IMU is valid.
Slots in ``ecu.observer.ekf_slots``; no allocation.
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_model import (
    body_accels,
    body_tilt,
    suspension_step,
    torque_pattern,
    wheel_load_dynamic,
)
from vecu.ecu.observer.ekf_slots import (
    A_AXF,
    A_AXF_D,
    A_AYF,
    A_AYF_D,
    A_FZ,
    A_HF,
    A_HF_D,
    A_LEARN_T,
    A_PSI,
    A_RESETS,
    A_STARTED,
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
    XAUX,
    XK,
    XP,
)
from vecu.ecu.observer.ekf_update import L_P0_BAX, L_P0_BAY, L_P0_BR, _clear, _mat, _vec
from vecu.ecu.observer.params import P_RR

NK = S.NK
BODY = (A_AYF, A_AYF_D, A_AXF, A_AXF_D, A_HF, A_HF_D)  # the body filters' auxiliaries
N_BODY = len(BODY)
T0_PATTERN = 1000.0  # [N m] initial sigma of the brake and drive torques (per unit pattern)
TDOT0_PATTERN = 300.0  # [N m/s] likewise of their rates
T0_WHEEL = 5.0  # [N m] initial sigma of one wheel's torque apart from them and the loads


@kernel
def ekf_init(x, u, p) -> None:
    """Initial state from the measured wheel speeds; offsets keep what was learnt before."""
    xk = x[XK : XK + NK]
    P = _mat(x, XP)
    aux = x[XAUX : XAUX + S.N_AUX]
    br, bay, bax = xk[KBR], xk[KBAY], xk[KBAX]
    learnt = aux[A_LEARN_T]
    resets = aux[A_RESETS]
    psi = aux[A_PSI]  # the yaw angle goes on through a restart (it is the gyro's integral)
    body = _vec(x, 0)  # (work vector, free here) the body filters go on too: the suspension
    for i in range(N_BODY):  # does not settle because the filter restarts
        body[i] = aux[BODY[i]]
    _clear(xk)
    for i in range(NK):
        for j in range(NK):
            P[i, j] = 0.0
    _clear(aux)
    v0 = 0.0
    for k in range(4):
        xk[KW + k] = u[S.OMEGA + k]
        v0 += 0.25 * u[S.OMEGA + k] * p[P_RR + k]
        P[KW + k, KW + k] = 0.1**2
        P[KFX + k, KFX + k] = 500.0**2
        P[KFY + k, KFY + k] = 500.0**2
    # torques: unknown in the brake and drive patterns (as their process noise, ``_predict``),
    # known to a few N m apart from them and the rolling resistance of each wheel's load
    # (step 1), so that the tire model's per-wheel errors do not become per-wheel torques
    # (measured, braking in a turn, vehicle 2: T_FR 10 N m off, Fx_FR 30 N, from the tire
    # model before the brakes came on)
    for i in range(4):
        for j in range(4):
            pattern = torque_pattern(p, i, j)
            P[KT + i, KT + j] = T0_PATTERN**2 * pattern
            P[KDT + i, KDT + j] = TDOT0_PATTERN**2 * pattern
        P[KT + i, KT + i] += T0_WHEEL**2
    xk[KVX] = v0
    P[KVX, KVX] = 0.5**2
    P[KVY, KVY] = 0.2**2
    P[KR, KR] = 0.05**2
    xk[KBR], xk[KBAY], xk[KBAX] = br, bay, bax
    P[KBR, KBR] = p[L_P0_BR] ** 2
    P[KBAY, KBAY] = p[L_P0_BAY] ** 2
    P[KBAX, KBAX] = p[L_P0_BAX] ** 2
    aux[A_LEARN_T] = learnt
    aux[A_RESETS] = resets
    aux[A_PSI] = psi
    for i in range(N_BODY):
        aux[BODY[i]] = body[i]
    aux[A_STARTED] = 1.0


@kernel
def ekf_freeze(x, u, p, y) -> None:
    """A cycle with the filter frozen (the ECU's inputs invalid beyond its coasting) and the
    IMU valid (u's AX, AY, YAW_RATE): the yaw angle integrates the gyro, the body filters
    and the loads follow the accelerometers (FZ stays sent, and right after the restart
    the loads are those of the body's state, not of a body at rest)."""
    aux = x[XAUX : XAUX + S.N_AUX]
    xk = x[XK : XK + NK]
    if aux[A_STARTED] == 0.0:
        return
    ax_c, ay_c = body_accels(u, aux, xk, p)
    roll, pitch = body_tilt(aux, p)
    aux[A_PSI] += 0.01 * (u[S.YAW_RATE] - xk[KBR]) / (math.cos(roll) * math.cos(pitch))
    x[S.PSI] = aux[A_PSI]
    suspension_step(aux, ax_c, ay_c, p, 0.001, 10)
    for k in range(4):
        y[S.FZ + k] = wheel_load_dynamic(p, aux, k, ax_c, ay_c)
        aux[A_FZ + k] = y[S.FZ + k]
