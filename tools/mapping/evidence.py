"""How much a log says about one relation y ~ x between two 100 Hz series (``check``).

``relate(x_raw, y_raw, mask)`` smooths both over ``WINDOW`` samples and measures, on the
samples in ``mask``:

- ``c``: the correlation of the smoothed series, and ``slope``: the least-squares slope of
  y on x. The true slope lies between the two regressions, y on x and x on y: noise in x
  biases the first towards 0, noise in y the second away from it, so ``bracket`` =
  (|slope|, |slope| / c^2) holds it whatever sensor is the noisy one;
- ``n_eff``: the number of independent samples (Bartlett: n / (1 + 2 sum_k rho_x(k)
  rho_y(k)), the sum up to the first lag where either autocorrelation is no longer positive) and
  ``z`` = atanh(|c|) sqrt(n_eff - 3), the correlation's significance in standard errors
  (Fisher); a slow drift shared by chance over a short log has a small n_eff and no z;
- ``snr``: the excitation of x relative to its own noise, std(smoothed x) over std(x -
  smoothed x): under 2, even a right signal cannot follow x closely, so a missing
  correlation proves nothing.

A relation is judged (``Relation.judged``) when |c| >= ``C_MIN`` and z >= ``Z_MIN``: a
correlation of independent sensors that strong and that significant is evidence however
small the motion (0.074 m/s^2 of r V is enough when the sensors' noise is smaller). It
is a "does not follow" when it is not judged although x was well excited (``snr`` >=
``SNR_JUDGE``, ``n_eff`` >= ``N_EFF_MIN``); anything else is not checked. The scale is
held against its expected range only when |c| >= ``C_SCALE`` (the bracket then spans under
1.56x); below, only against unit factors (9.81, 57.3: far outside any bracket): on the
Subaru log's 10 s windows, brackets of c = 0.66..0.73 missed the yaw rate's true scale
(quantized wheel speeds), those of c >= 0.8 never did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WINDOW = 25  # cycles: 0.25 s moving average
MIN_SAMPLES = 100  # 1 s at 100 Hz
C_MIN = 0.5  # |correlation| needed to judge a sign
C_SCALE = 0.8  # |correlation| needed to judge a scale against its range (bracket < 1.56x)
Z_MIN = 3.0  # its significance, in standard errors of atanh(c)
SNR_JUDGE = 2.0  # excitation over noise above which a right signal must correlate
N_EFF_MIN = 10.0  # independent samples needed to call a missing correlation wrong
MAX_LAG = 2000  # cycles (20 s): the Bartlett sum stops here at the latest


@dataclass(frozen=True)
class Relation:
    c: float  # correlation of the smoothed series (NaN: too few samples)
    slope: float  # least-squares slope of y on x
    n: int  # samples used
    n_eff: float  # independent samples among them
    z: float  # significance of c (standard errors)
    snr: float  # excitation of x over its noise
    std_x: float  # [x's unit] std of smoothed x
    noise_x: float  # [x's unit] std of x - smoothed x

    @property
    def judged(self) -> bool:
        return abs(self.c) >= C_MIN and self.z >= Z_MIN

    @property
    def refutes(self) -> bool:
        """x moved well, yet y does not follow it."""
        return not self.judged and self.snr >= SNR_JUDGE and self.n_eff >= N_EFF_MIN

    @property
    def bracket(self) -> tuple[float, float]:
        """(low, high) of |slope| between the regressions of y on x and of x on y."""
        a = abs(self.slope)
        return a, a / max(self.c**2, 1e-12)


def smooth(x: np.ndarray, n: int = WINDOW) -> np.ndarray:
    """Moving average over ``n`` samples, NaN-aware (NaN where the window is all NaN)."""
    good = np.isfinite(x)
    k = np.ones(n)
    s = np.convolve(np.where(good, x, 0.0), k, mode="same")
    c = np.convolve(good.astype(float), k, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(c > n / 2, s / np.maximum(c, 1), np.nan)


def _autocorr(x: np.ndarray, lags: int) -> np.ndarray:
    n = x.size
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[: min(lags, n)]
    return acf / acf[0] if acf[0] > 0 else np.zeros_like(acf)


def effective_samples(xs: np.ndarray, ys: np.ndarray) -> float:
    """Bartlett's independent samples of two centred, autocorrelated series."""
    n = xs.size
    rx, ry = _autocorr(xs, MAX_LAG)[1:], _autocorr(ys, MAX_LAG)[1:]
    stop = np.flatnonzero((rx <= 0) | (ry <= 0))
    total = float((rx * ry)[: stop[0] if stop.size else rx.size].sum())
    return float(min(n, max(1.0, n / (1 + 2 * total))))


def relate(x_raw: np.ndarray, y_raw: np.ndarray, mask: np.ndarray) -> Relation:
    """The relation of ``y_raw`` to ``x_raw`` (raw 100 Hz series) over ``mask``."""
    x, y = smooth(x_raw), smooth(y_raw)
    m = mask & np.isfinite(x) & np.isfinite(y)
    n = int(m.sum())
    if n < MIN_SAMPLES:
        return Relation(math.nan, math.nan, n, 0.0, 0.0, 0.0, 0.0, 0.0)
    xs, ys = x[m] - x[m].mean(), y[m] - y[m].mean()
    sx, sy = float(np.sqrt(np.mean(xs**2))), float(np.sqrt(np.mean(ys**2)))
    resid = (x_raw - x)[m & np.isfinite(x_raw)]
    noise = float(np.std(resid)) if resid.size else 0.0
    snr = sx / noise if noise > 0 else (math.inf if sx > 0 else 0.0)
    if sx == 0 or sy == 0:
        return Relation(0.0, math.nan, n, float(n), 0.0, snr, sx, noise)
    c = float(np.mean(xs * ys) / (sx * sy))
    n_eff = effective_samples(xs, ys)
    z = math.atanh(min(abs(c), 0.999999)) * math.sqrt(max(n_eff - 3, 0.0))
    return Relation(c, float(np.mean(xs * ys) / sx**2), n, n_eff, z, snr, sx, noise)
