"""Guards ``ecu.observer.ekf_update.update``: one scalar update with a Schmidt gain.

Outside learning the offsets are "consider" states (their gain is zeroed). The short form
P -= K H P is right only for the optimal gain; for a Schmidt gain the covariance must be the
exact Joseph form (I - K H) P (I - K H)' + K R K', which stays symmetric and positive
definite, leaves the consider states' own covariance unchanged and the offsets themselves
untouched. ``update`` is called directly (a plain function over arrays).
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer.ekf_slots import KBAX, KBAY, KBR, KR, KVX, KW
from vecu.ecu.observer.ekf_update import LEARN_ALL, LEARN_NONE, update
from vecu.ecu.observer.slots import NK

OFFSETS = (KBR, KBAY, KBAX)


def _problem(seed: int):
    """A random SPD covariance with strong offset correlations and a gyro-like H."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(NK, NK))
    P = a @ a.T / NK + 0.05 * np.eye(NK)
    H = np.zeros(NK)
    H[KR], H[KBR], H[KVX], H[KW + 1] = 0.98, 1.0, 0.3, -0.2  # the offset enters the measurement
    H[KBAX] = 0.5
    xk = rng.normal(size=NK)
    return P, H, xk


def _joseph(P: np.ndarray, H: np.ndarray, rvar: float, zero: tuple[int, ...]) -> np.ndarray:
    s = H @ P @ H + rvar
    K = P @ H / s
    K[list(zero)] = 0.0
    A = np.eye(NK) - np.outer(K, H)
    return A @ P @ A.T + rvar * np.outer(K, K)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_schmidt_update_is_the_exact_joseph_form(seed: int) -> None:
    P, H, xk = _problem(seed)
    rvar, nu = 0.3, 0.7
    expected = _joseph(P, H, rvar, OFFSETS)
    x0, P0 = xk.copy(), P.copy()
    PH, K = np.zeros(NK), np.zeros(NK)
    nis = update(xk, P, H, nu, rvar, 0.0, PH, K, LEARN_NONE)
    assert nis == pytest.approx(nu * nu / (H @ P0 @ H + rvar))
    err = np.abs(P - expected).max() / np.abs(expected).max()
    assert err < 1e-12, f"covariance off the Joseph form by {err:.2e} (relative)"
    assert np.allclose(P, P.T, rtol=0.0, atol=1e-12), "covariance lost its symmetry"
    assert np.linalg.eigvalsh(P).min() > 0.0, "covariance not positive definite"
    for b in OFFSETS:  # consider states: neither their value nor their own variance moves
        assert xk[b] == x0[b]
        assert P[b, b] == pytest.approx(P0[b, b], rel=1e-12), f"variance of consider state {b}"


def test_learning_update_is_the_optimal_one() -> None:
    P, H, xk = _problem(3)
    rvar = 0.3
    s = H @ P @ H + rvar
    expected = P - np.outer(P @ H, P @ H) / s
    joseph = _joseph(P, H, rvar, ())
    x0 = xk.copy()
    PH, K = np.zeros(NK), np.zeros(NK)
    update(xk, P, H, 0.2, rvar, 0.0, PH, K, LEARN_ALL)
    assert np.abs(P - expected).max() < 1e-12 * np.abs(expected).max()
    assert np.abs(P - joseph).max() < 1e-12 * np.abs(joseph).max()
    assert all(xk[b] != x0[b] for b in OFFSETS)  # learning: the offsets are corrected


def test_a_gated_update_changes_nothing() -> None:
    P, H, xk = _problem(4)
    rvar = 0.01
    s = H @ P @ H + rvar
    nu = 6.0 * np.sqrt(s)
    x0, P0 = xk.copy(), P.copy()
    nis = update(xk, P, H, nu, rvar, 5.0, np.zeros(NK), np.zeros(NK), LEARN_NONE)
    assert nis == pytest.approx(-36.0)
    assert np.array_equal(xk, x0) and np.array_equal(P, P0)
