"""The ECU cycle and the first-order low-pass of every runtime monitor; how the sensors'
cross-checks judge a residual and take a noisy signal's rate of change.

DT, ``lowpass`` and ``mean_wheel_speed`` serve every monitor of ``ecu.runtime`` (integrity
and its checks); ``judge`` and ``rate`` the cross-checks (``crosscheck``: gyro, ay, ax;
``steering``). A residual is judged twice (``judge``): low-passed over the check's G_X_TAU
against its limit, and over FAST_TAU against FAST_FACTOR times it, so that a gross fault is
out within a cycle or two; once beyond, it stays so until evidence (a manoeuvre that excites
the sensor) shows it below half of both limits.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_RR

DT = 0.01  # [s] ECU cycle
FAST_TAU = 0.03  # [s] the fast stage of each residual (a gross fault within a cycle or two) ...
FAST_FACTOR = 2.0  # [-] ... judged against this many times the limit (measured fault-free:
# ay 0.50, steering 0.40, gyro 0.94, ax 1.47 of their limits at FAST_TAU: ax's limit is capped
# by the wheels' own dv/dt, see crosscheck.check_sensors)
RATE_SMOOTH = 0.1  # [s] low-pass of a signal before its rate of change is taken (``rate``)
DRDT_TAU = 0.05  # [s] low-pass of the rate (the limits' transient allowance)


@kernel
def lowpass(x, i: int, value: float, a: float) -> float:
    """x[i] one step of a first-order low-pass (a = dt / tau) towards value; returns it."""
    x[i] += a * (value - x[i])
    return x[i]


@kernel
def mean_wheel_speed(u, p) -> float:
    """[m/s] the mean of the four wheel speeds of u times their rolling radii (no slips)."""
    v = 0.0
    for k in range(4):
        v += 0.25 * u[ob.OMEGA + k] * p[P_RR + k]
    return v


@kernel
def rate(x, i_smooth: int, i_rate: int, value: float) -> float:
    """The rate of change of a noisy signal: low-passed first (RATE_SMOOTH), then its
    difference low-passed (DRDT_TAU); raw differences of the gyro are its noise, ~0.14 rad/s^2
    a cycle, where a steady turn must read below STEADY_DRDT."""
    old = x[i_smooth]
    new = lowpass(x, i_smooth, value, DT / RATE_SMOOTH)
    return lowpass(x, i_rate, (new - old) / DT, DT / DRDT_TAU)


@kernel
def share(x, i: int, lim: float) -> float:
    """How far residual i is towards ``judge``'s verdict: the larger of its slow stage x[i]
    over ``lim`` and its fast stage x[i + 1] over FAST_FACTOR ``lim`` (beyond 1: judged so)."""
    return max(abs(x[i]) / lim, abs(x[i + 1]) / (FAST_FACTOR * lim))


@kernel
def judge(x, i: int, value: float, a: float, lim: float, was: bool, evidence: bool) -> bool:
    """One residual, slow (x[i], low-pass factor ``a``) and fast (x[i + 1], FAST_TAU,
    FAST_FACTOR x the limit): True when it is beyond; once so, until evidence shows it below
    half of both."""
    slow = lowpass(x, i, value, a)
    fast = lowpass(x, i + 1, value, DT / FAST_TAU)
    if was:
        return not (evidence and abs(slow) < 0.5 * lim and abs(fast) < 0.5 * FAST_FACTOR * lim)
    return abs(slow) > lim or abs(fast) > FAST_FACTOR * lim
