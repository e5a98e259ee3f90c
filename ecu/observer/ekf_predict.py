"""The ekf mode's prediction: the mean over a 10 ms cycle and its covariance (step 4).

Of ``ekf.ekf_cycle`` (its docstring, step 4): the mean takes STEPS explicit Euler steps of
STEP_S of the process model (``ekf_model.process_step``); the transition matrix Phi is the
Jacobian of that same map by forward differences (not of one 10 ms step: the two differ in
second order, a torque rate reaches the wheel speed within the cycle only through the ten
steps), P = Phi P Phi' + Q dt with the process noises of the [estimator] block (``ekf_update``'s
N_Q* slots), the torques' in the brake and drive patterns (``ekf_model.torque_pattern``), and P
symmetrised. Work matrices and vectors are views of x (``ekf_update._mat``, ``_vec``): no
allocation.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_model import process_step, torque_pattern, wheel_trig
from vecu.ecu.observer.ekf_slots import (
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
    XK,
    XP,
    XPHI,
    XW,
)
from vecu.ecu.observer.ekf_update import (
    N_QBAX,
    N_QBAY,
    N_QBR,
    N_QDT,
    N_QFX,
    N_QFXR,
    N_QFY,
    N_QR,
    N_QT,
    N_QTW,
    N_QV,
    N_QW,
    _mat,
    _vec,
)
from vecu.ecu.observer.params import P_RL

NK = S.NK
STEPS, STEP_S = 10, 0.001  # the mean's integration over a cycle: Euler steps of 1 ms


@kernel
def _integrate(x0, out, tmp, cs, p) -> None:
    """The mean's integration over one cycle: STEPS explicit Euler steps of STEP_S from x0
    into out (tmp: work; cs: ``wheel_trig``)."""
    for i in range(NK):
        out[i] = x0[i]
    for _ in range(STEPS):
        process_step(out, tmp, cs, p, STEP_S)
        for i in range(NK):
            out[i] = tmp[i]


@kernel
def predict(x, u, p) -> None:
    """Step 4: the mean over the 10 ms cycle (10 x 1 ms) and the covariance with the
    transition matrix of that same integration (Phi by differences of it)."""
    xk = x[XK : XK + NK]
    P = _mat(x, XP)
    Phi = _mat(x, XPHI)
    Wm = _mat(x, XW)
    base, xp, tmp, stepped = _vec(x, 0), _vec(x, 1), _vec(x, 2), _vec(x, 3)
    cs = _vec(x, 4)  # (work vector 4, P H', is free here: the updates are done)
    wheel_trig(u[S.DELTA :], cs)
    dtc = 0.01
    # Phi is the Jacobian of the map the mean takes (ten 1 ms steps), not of one 10 ms step:
    # the two differ in second order (a torque rate reaches the wheel speed within the cycle
    # only through the ten steps; issue 24, "a sound filter")
    _integrate(xk, base, tmp, cs, p)
    for j in range(NK):
        for i in range(NK):
            xp[i] = xk[i]
        h = 1e-6 * max(1.0, abs(xk[j]))
        xp[j] += h
        _integrate(xp, stepped, tmp, cs, p)
        for i in range(NK):
            Phi[i, j] = (stepped[i] - base[i]) / h
    for i in range(NK):  # Wm = Phi P
        for j in range(NK):
            s = 0.0
            for k in range(NK):
                s += Phi[i, k] * P[k, j]
            Wm[i, j] = s
    for i in range(NK):  # P = Wm Phi'
        for j in range(NK):
            s = 0.0
            for k in range(NK):
                s += Wm[i, k] * Phi[j, k]
            P[i, j] = s
    for k in range(4):
        P[KW + k, KW + k] += p[N_QW] * dtc
        # Fx follows a torque ramp (Tdot / R): a small random walk while the torque is steady
        # smooths the wheel-speed noise, the ramp's share lets it follow a brake or throttle
        # onset (training set, vehicles 1 and 2: Fx relative RMS 0.063 / 0.055 -> 0.058 /
        # 0.049; a lower q_fx alone gave 0.068 on a calibration drive, a mean that followed
        # Tdot / R 0.073-0.079 on a braking turn: the torque rate's noise)
        ramp = xk[KDT + k] / p[P_RL + k]
        P[KFX + k, KFX + k] += (p[N_QFX] + p[N_QFXR] * ramp * ramp) * dtc
        P[KFY + k, KFY + k] += p[N_QFY] * dtc
    for i in range(4):
        for j in range(4):
            pattern = torque_pattern(p, i, j)
            P[KDT + i, KDT + j] += p[N_QDT] * pattern * dtc
            P[KT + i, KT + j] += p[N_QT] * pattern * dtc
        P[KT + i, KT + i] += p[N_QTW] * dtc
    P[KVX, KVX] += p[N_QV] * dtc
    P[KVY, KVY] += p[N_QV] * dtc
    P[KR, KR] += p[N_QR] * dtc
    P[KBR, KBR] += p[N_QBR] * dtc
    P[KBAY, KBAY] += p[N_QBAY] * dtc
    P[KBAX, KBAX] += p[N_QBAX] * dtc
    for i in range(NK):
        for j in range(i + 1, NK):
            a = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = a
            P[j, i] = a
    for i in range(NK):
        xk[i] = base[i]
