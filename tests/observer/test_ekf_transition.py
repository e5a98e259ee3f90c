"""The ekf's transition matrix is the Jacobian of the map its mean takes (issue 24, part 4).

``ekf_predict.predict`` moves the mean with ten 1 ms Euler steps of the process model; the
covariance must be propagated with the Jacobian of that same ten-step map, not of one 10 ms
step (they differ in second order: within one 10 ms Euler step a torque rate does not reach
the wheel speed at all, through ten steps it does, by ~dt^2 / (2 J)). The oracle here is an
independent Jacobian of the ten-step map, by central differences in Python, at a state
taken from a real run (multi-body plant, vehicle 2, braking in a turn: torques ramping,
steering on, every coupling live).
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import MODE_EKF, ekf_predict
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.ekf_model import process_step, wheel_trig
from vecu.ecu.observer.ekf_slots import KDT, KT, KVX, KW, XK, XP, XPHI
from vecu.tools.rig.embedded import EmbeddedRun

NK = S.NK


@pytest.fixture(scope="module")
def state():
    # 4.6 s: in the brake ramp of the braking in a turn
    run = EmbeddedRun("paper_braking_in_turn", mode=MODE_EKF, vehicle=2, truth=False, duration=4.6)
    run.run()
    return run.ecu.x.copy(), run.ecu.u.copy(), run.ecu.p.copy()


def _ten_steps(xk: np.ndarray, cs: np.ndarray, p: np.ndarray) -> np.ndarray:
    out, tmp = xk.copy(), np.empty(NK)
    for _ in range(10):
        process_step(out, tmp, cs, p, 0.001)
        out[:] = tmp
    return out


def _jacobian(xk: np.ndarray, cs: np.ndarray, p: np.ndarray) -> np.ndarray:
    J = np.empty((NK, NK))
    for j in range(NK):
        h = 1e-4 * max(1.0, abs(xk[j]))
        e = np.zeros(NK)
        e[j] = h
        J[:, j] = (_ten_steps(xk + e, cs, p) - _ten_steps(xk - e, cs, p)) / (2.0 * h)
    return J


def test_phi_is_the_jacobian_of_the_means_ten_steps(state):
    x, u, p = (a.copy() for a in state)
    xk = x[XK : XK + NK].copy()
    cs = np.empty(8)
    wheel_trig(u[S.DELTA :], cs)
    oracle = _jacobian(xk, cs, p)
    mean = _ten_steps(xk, cs, p)
    ekf_predict.predict(x, u, p)
    phi = x[XPHI : XPHI + NK * NK].reshape(NK, NK)
    # the mean went exactly where the ten steps go
    np.testing.assert_allclose(x[XK : XK + NK], mean, rtol=1e-12, atol=1e-12)
    # every entry of Phi within differencing noise of the oracle's
    np.testing.assert_allclose(phi, oracle, rtol=1e-5, atol=1e-8)
    # the second-order couplings are there: a torque rate reaches the wheel speed, the
    # speeds reach themselves through the yaw rate (not only the one-step entries)
    for k in range(4):
        assert phi[KW + k, KDT + k] > 0.5 * oracle[KW + k, KDT + k] > 0.0
    assert abs(phi[KVX, KVX] - 1.0) < 1e-2


def test_the_covariance_is_propagated_with_that_phi(state):
    x, u, p = (a.copy() for a in state)
    P0 = x[XP : XP + NK * NK].reshape(NK, NK).copy()
    ekf_predict.predict(x, u, p)
    phi = x[XPHI : XPHI + NK * NK].reshape(NK, NK)
    P1 = x[XP : XP + NK * NK].reshape(NK, NK)
    # P1 = Phi P0 Phi' + Q dt with Q diagonal but for the torque patterns: off the torque
    # blocks, the product alone
    expect = phi @ P0 @ phi.T
    off = np.ones((NK, NK), dtype=bool)
    np.fill_diagonal(off, False)
    t_blocks = np.zeros((NK, NK), dtype=bool)  # the torques' and their rates' patterns
    t_blocks[KT : KT + 4, KT : KT + 4] = True
    t_blocks[KDT : KDT + 4, KDT : KDT + 4] = True
    mask = off & ~t_blocks
    np.testing.assert_allclose(P1[mask], expect[mask], rtol=1e-9, atol=1e-9)
    # positive semi-definite up to rounding, on the correlation scale (P's own spans 1e-10 to
    # 1e7): two directions are singular by design, the torque rates' left-right differences,
    # whose noise follows the brake and drive patterns only (``torque_pattern``)
    d = 1.0 / np.sqrt(np.diag(P1))
    corr = P1 * d[:, None] * d[None, :]
    assert np.allclose(P1, P1.T, rtol=0.0, atol=0.0)
    assert np.linalg.eigvalsh(corr).min() > -1e-12
