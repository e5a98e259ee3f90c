"""The body's tilt dynamics from a drive (``tools.identify.drive.tilt``): taken from the drive
only where the drive resolves them.

Pass criteria, on an IMU-minus-kinematics signal made by the ECU's own suspension filter
(g k F(u; 14 rad/s, 0.3)) with 0.15 m/s^2 of scatter:
  * the kinematics a series of acceleration steps (every frequency excited): the fitted
    frequency within 2 rad/s and the damping within 0.1 of the signal's, source "drive";
  * the kinematics a slow sweep only (0.3 Hz, far below the body's frequency: every filter
    of the grid passes it nearly alike, and the best node, 16.5 rad/s and 0.45, fits the
    residual 0.1 % better than the prior's): the prior's frequency and damping with a note
    that the drive did not resolve them, the gradient still fitted (within 10 %);
  * the rows of a braking and the ``SETTLE`` rows after it are not free rolling (the pitch
    fit's rows).
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.tools.identify.drive import tilt
from vecu.tools.identify.drive.sheet import G
from vecu.tools.identify.filters import filtered

pytest.importorskip("scipy")

W, ZETA, K = 14.0, 0.3, 0.006  # [rad/s], [-], [rad per m/s^2]
N = 3000  # 30 s of 10 ms rows


def _fit(u: np.ndarray) -> tilt.AxisFit:
    rng = np.random.default_rng(1)
    y = G * K * filtered(u, W, ZETA) + rng.normal(0.0, 0.15, u.size)
    mask = np.ones(u.size, bool)
    mask[: tilt.WARMUP] = False
    return tilt._axis("pitch", [u], [y], [mask], int(mask.sum()), 0.0)


def test_steps_resolve_the_dynamics():
    u = np.repeat(np.resize([0.0, 3.0, -4.0, 2.0, -2.0, 0.0], 30), 100)[:N]
    fit = _fit(u)
    assert fit.source == "drive" and not fit.note, fit
    assert abs(fit.frequency - W) < 2.0 and abs(fit.damping - ZETA) < 0.1, fit


def test_a_slow_sweep_leaves_the_dynamics_to_the_prior():
    t = np.arange(N) * 0.01
    fit = _fit(3.0 * np.sin(2.0 * np.pi * 0.3 * t))  # the best node: 16.5 rad/s, 0.45
    w, z, _ = tilt.PRIOR["pitch"]
    assert (fit.frequency, fit.damping) == (w, z), fit
    assert "not resolved" in fit.note, fit
    assert abs(fit.gradient / K - 1.0) < 0.1, fit


def test_rows_just_after_a_braking_are_not_free_rolling():
    """A released wheel's slip decays for a while: the pitch fit waits ``SETTLE`` rows."""

    class Rows:
        ax = np.concatenate([np.zeros(50), np.full(40, -6.0), np.zeros(100)])

    free = tilt._rolling_free(Rows())
    assert free[:50].all() and not free[50:90].any()
    assert not free[90 : 90 + tilt.SETTLE].any() and free[90 + tilt.SETTLE :].all()
