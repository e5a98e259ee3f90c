"""A naive numpy formulation of one paper-mode Euler observer step, for the benchmark only.

The same equations as ``ecu.observer.model.deriv`` (KIND_PAPER) and ``uio.observer_step``
(explicit Euler, no outputs, no convergence monitor, no clamping), written the way one would
first write them with numpy: per-wheel vectors, a fresh array per operation.
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.observer import params as P
from vecu.ecu.observer import slots as S


def numpy_observer_step(x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float) -> None:
    """One paper-mode Euler step of x in place (allocates on every operation)."""
    vx, vy, r = x[S.VX], x[S.VY], x[S.R]
    m, lf, lr = p[P.P_M], p[P.P_LF], p[P.P_LR]
    wb = lf + lr
    xs = np.array([lf, lf, -lr, -lr])
    ys = np.array([p[P.P_EF], -p[P.P_EF], p[P.P_ER], -p[P.P_ER]])
    side = np.array([-1.0, 1.0, -1.0, 1.0])
    d = u[S.DELTA : S.DELTA + 4]
    cd, sd = np.cos(d), np.sin(d)
    vxb = vx - r * ys
    vyb = vy + r * xs
    v_lon = vxb * cd + vyb * sd
    v_lat = -vxb * sd + vyb * cd
    share = lr / wb
    h, g0, ax, ay = p[P.P_H], p[P.P_G], u[S.AX], u[S.AY]
    stat = np.array([lr, lr, lf, lf]) * m * g0 / (2 * wb)
    lon = np.array([-1.0, -1.0, 1.0, 1.0]) * m * h * ax / (2 * wb)
    lat_share = np.array([share, share, 1 - share, 1 - share])
    half = np.array([p[P.P_EF], p[P.P_EF], p[P.P_ER], p[P.P_ER]])
    fz = np.maximum(stat + lon + side * lat_share * m * h * ay / (2 * half), 0.0)
    den = np.maximum(np.abs(v_lon), p[P.P_V_MIN])
    w_meas = u[S.OMEGA : S.OMEGA + 4]
    gl = (w_meas * p[P.P_RR : P.P_RR + 4] - v_lon) / den
    gt = -v_lat / den
    g = np.sqrt(gl**2 + gt**2)
    c1, c2, c3 = p[P.P_C1 : P.P_C1 + 4], p[P.P_C2 : P.P_C2 + 4], p[P.P_C3 : P.P_C3 + 4]
    ge = np.minimum(g, p[P.P_G_MAX])
    mu = np.maximum(c1 * (1 - np.exp(-c2 * ge)) - c3 * ge, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mog = np.where(g < 1e-9, c1 * c2 - c3, mu / np.where(g < 1e-9, 1.0, g))
    fx, fy = x[S.FX : S.FX + 4], x[S.FY : S.FY + 4]
    dfx = den / p[P.P_SIGX : P.P_SIGX + 4] * (gl * mog * fz - fx)
    dfy = den / p[P.P_SIGY : P.P_SIGY + 4] * (gt * mog * fz - fy)
    fxb = fx * cd - fy * sd
    fyb = fx * sd + fy * cd
    mz = np.sum(xs * fyb - ys * fxb)
    iw = p[P.P_IW : P.P_IW + 4]
    e = w_meas - x[S.W : S.W + 4]
    theta = p[P.P_THETA]
    dw = (-p[P.P_RL : P.P_RL + 4] * fx + x[S.T : S.T + 4]) / iw + 2 * theta * e
    dtq = theta**2 * iw * e if abs(vx) >= p[P.P_V_LOW] else np.zeros(4)
    dvx = (np.sum(fxb) - p[P.P_DRAG] * vx * abs(vx)) / m + r * vy
    dvy = np.sum(fyb) / m - r * vx
    x[S.W : S.W + 4] += dt * dw
    x[S.FX : S.FX + 4] += dt * dfx
    x[S.FY : S.FY + 4] += dt * dfy
    x[S.T : S.T + 4] += dt * dtq
    x[S.VX] += dt * dvx
    x[S.VY] += dt * dvy
    x[S.R] += dt * mz / p[P.P_IZZ]
    x[S.PSI] += dt * r
