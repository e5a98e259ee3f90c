"""ABS wheel-speed sensors: a toothed wheel per corner and the ABS ECU's period measurement.

Sensor (called at every plant step, ``advance``):
    state   phi_w [rad]  wheel angle, integrated with the trapezoidal rule from the truth
            omega_w [rad/s] (signed: a reversing wheel passes edges backwards)
    edges   one edge per tooth, at the angles ``rev * 2 pi + bound_w[k]`` with
            ``bound_w[k] = k p + e_wk``, p = 2 pi / teeth, e_wk ~ N(0, (pitch_error p)^2) fixed
            per wheel (drawn once from the seed). The edge time is interpolated linearly inside
            the plant step, then floored to the capture timer resolution ``timer_res_ns``, as an
            input-capture unit would latch it. Timestamps go into a ring buffer per wheel.
ECU side (called at every 100 Hz sample, ``measure``):
    n edges in the window (t - window, t]: speed = (n - 1) p / (t_last - t_first)  [rad/s]
    (the ECU knows only the nominal pitch p, so tooth errors become a ripple at the wheel's
    rotation harmonics). With fewer than 2 edges in the window the last period is used
    (low speed: the period is longer than the window); quality DEGRADED when that period's
    first edge is older than ``degraded_age_ns``. In every case the speed is capped at
    p / (t - t_last - timer_res): no edge for that long means the wheel has turned less than
    one pitch (this is what makes the estimate fall to zero when the wheel locks). No edge for
    ``timeout_ns`` or fewer than 2 edges ever: NOT_AVAILABLE and NaN (sent as the invalid raw).
Output: unsigned speed [rad/s] and quality code per wheel, order FL, FR, RL, RR.
The measurement is the mean speed between the first and last edge of the window, so it lags
the sample instant by half the window plus up to one tooth period (no compensation, as in a
plain ABS ECU). Error at constant speed without pitch error: |e| <= omega * 3 timer_res /
window (n edges span (n - 1) periods >= max(1 period, window - 2 periods) >= window / 3),
i.e. 0.18 rad/s at 600 rad/s, 0.015 rad/s at 50 rad/s with the 1 us timer.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.plant.sensors.config import AbsConfig
from vecu.plant.sensors.slots import Q_DEGRADED, Q_NOT_AVAILABLE, Q_OK

TWO_PI = 2.0 * math.pi


@kernel
def _boundary(bounds, w, j, teeth):
    """Angle [rad] of cumulative edge index j of wheel w (j may be negative)."""
    return (j // teeth) * 6.283185307179586 + bounds[w, j % teeth]


@kernel
def abs_advance(phi, omega_prev, j_next, ring, head, count, bounds, omega, t0_ns, t1_ns, res_ns):
    """Turn every wheel from t0_ns to t1_ns and latch the edges it passes.

    phi, omega_prev: (4,) float64 state; j_next: (4,) int64, the index of the first edge
    ahead of phi (invariant: boundary(j_next - 1) <= phi < boundary(j_next)); ring: (4, R)
    int64 edge times [ns]; head, count: (4,) int64 next write position and edges ever;
    omega: (4,) truth [rad/s]. A non-finite omega leaves that wheel unchanged.
    """
    teeth = bounds.shape[1]
    nring = ring.shape[1]
    dt_ns = t1_ns - t0_ns
    for w in range(4):
        om = omega[w]
        if not math.isfinite(om):
            continue
        if dt_ns <= 0:
            omega_prev[w] = om
            continue
        p0 = phi[w]
        p1 = p0 + 0.5 * (omega_prev[w] + om) * (dt_ns * 1e-9)
        j = j_next[w]
        passed = 0
        # forward: edges in (p0, p1]
        a = _boundary(bounds, w, j, teeth)
        while a <= p1 and passed < nring:
            te = t0_ns + (a - p0) / (p1 - p0) * dt_ns
            ring[w, head[w]] = (np.int64(te) // res_ns) * res_ns
            head[w] = (head[w] + 1) % nring
            count[w] += 1
            passed += 1
            j += 1
            a = _boundary(bounds, w, j, teeth)
        # backward: edges in [p1, p0) (the wheel turns backwards, a passive sensor still sees them)
        a = _boundary(bounds, w, j - 1, teeth)
        while a > p1 and passed < nring:
            te = t0_ns + (p0 - a) / (p0 - p1) * dt_ns
            ring[w, head[w]] = (np.int64(te) // res_ns) * res_ns
            head[w] = (head[w] + 1) % nring
            count[w] += 1
            passed += 1
            j -= 1
            a = _boundary(bounds, w, j - 1, teeth)
        j_next[w] = j
        phi[w] = p1
        omega_prev[w] = om


@kernel
def abs_step(phi, omega_prev, j_next, ring, head, count, bounds, omega, t_last, t_ns, res_ns):
    """One plant step to ``t_ns`` (``abs_advance`` from ``t_last[0]``); the first step only
    takes ``omega`` as the starting speeds. ``t_last`` (1,) int64: the last step's time, -1
    before the first, set to ``t_ns``."""
    if t_last[0] < 0:
        omega_prev[:] = omega
    else:
        abs_advance(phi, omega_prev, j_next, ring, head, count, bounds, omega, t_last[0], t_ns,
                    res_ns)  # fmt: skip
    t_last[0] = t_ns


@kernel
def abs_measure(
    ring, head, count, t_ns, pitch, window_ns, degraded_age_ns, timeout_ns, res_ns, out, q
):
    """Period measurement at t_ns: writes speed [rad/s] (NaN if not available) to out[0:4]
    and the quality code to q[0:4] (both views into the measurement vector)."""
    nring = ring.shape[1]
    for w in range(4):
        n = count[w]
        if n < 2:
            out[w] = np.nan
            q[w] = Q_NOT_AVAILABLE
            continue
        h = head[w]
        last = ring[w, (h - 1) % nring]
        since = t_ns - last
        if since > timeout_ns:
            out[w] = np.nan
            q[w] = Q_NOT_AVAILABLE
            continue
        first = last
        k = 1
        kmax = min(n, nring)
        while k < kmax:
            e = ring[w, (h - 1 - k) % nring]
            if e <= t_ns - window_ns:
                break
            first = e
            k += 1
        quality = Q_OK
        if k < 2:  # period longer than the window: use the last period
            first = ring[w, (h - 2) % nring]
            k = 2
            if t_ns - first > degraded_age_ns:
                quality = Q_DEGRADED
        span = last - first
        if span <= 0:  # two edges in one timer tick: the timer cannot resolve this speed
            out[w] = np.nan
            q[w] = Q_NOT_AVAILABLE
            continue
        speed = (k - 1) * pitch / (span * 1e-9)
        # the last edge may have come up to one timer tick after its latched time: cap with
        # the shortest possible time since it, so a steady wheel is never capped
        since -= res_ns
        if since > 0:
            cap = pitch / (since * 1e-9)
            if cap < speed:
                speed = cap
        out[w] = speed
        q[w] = quality


class ToothedWheels:
    """The four ABS sensors of a car; ``advance`` per plant step, ``measure`` per sample."""

    def __init__(self, cfg: AbsConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.pitch = TWO_PI / cfg.teeth  # [rad] nominal tooth pitch
        k = np.arange(cfg.teeth, dtype=np.float64)
        err = rng.standard_normal((4, cfg.teeth)) * (cfg.pitch_error * self.pitch)
        # keep edges ordered even for a wild draw (|e| < 0.4 p)
        np.clip(err, -0.4 * self.pitch, 0.4 * self.pitch, out=err)
        self.bounds = k[None, :] * self.pitch + err  # [rad] (4, teeth)
        self.pitch_errors = err  # [rad] per wheel and tooth, for tests and plots
        self.phi0 = rng.uniform(0.0, TWO_PI, 4)  # [rad] initial wheel phase, wheels not aligned
        self.phi = self.phi0.copy()
        self.j_next = np.zeros(4, dtype=np.int64)
        for w in range(4):
            self.j_next[w] = int(np.searchsorted(self.bounds[w], self.phi[w], side="right"))
        self.omega_prev = np.zeros(4)
        self.ring = np.zeros((4, cfg.ring), dtype=np.int64)
        self.head = np.zeros(4, dtype=np.int64)
        self.count = np.zeros(4, dtype=np.int64)
        self.t_last = np.full(1, -1, dtype=np.int64)  # [ns] last plant step, -1 before one

    @property
    def t_ns(self) -> int:
        """[ns] time of the last plant step, -1 before the first one."""
        return int(self.t_last[0])

    def step_arrays(self) -> tuple:
        """The arguments of ``abs_step`` before ``omega`` (the compiled plant step's hook)."""
        return (self.phi, self.omega_prev, self.j_next, self.ring, self.head, self.count,
                self.bounds)  # fmt: skip

    def advance(self, omega: np.ndarray, t_ns: int) -> None:
        """Plant step to t_ns with wheel speeds ``omega`` (4,) [rad/s]."""
        abs_step(*self.step_arrays(), omega, self.t_last, t_ns, self.cfg.timer_res_ns)

    def measure(self, t_ns: int, out: np.ndarray, quality: np.ndarray) -> None:
        """Write the four measured speeds [rad/s] and quality codes (views of length 4)."""
        c = self.cfg
        abs_measure(
            self.ring, self.head, self.count, t_ns, self.pitch, c.window_ns,
            c.degraded_age_ns, c.timeout_ns, c.timer_res_ns, out, quality,
        )  # fmt: skip

    def edges(self, w: int) -> np.ndarray:
        """The stored edge times [ns] of wheel ``w``, oldest first (a copy; for tests/plots)."""
        n = int(min(self.count[w], self.ring.shape[1]))
        h = int(self.head[w])
        idx = (h - n + np.arange(n)) % self.ring.shape[1]
        return self.ring[w, idx].copy()
