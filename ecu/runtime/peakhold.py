"""The axles' left/right check while a wheel works near its tire's peak: held, followed on.

Used by ``integrity.check_wheels``. Near the peak the tire curve is flat: the slip is not set by
the force (ABS, a wheel locking or spinning), so the expected slips (``slips``) tell nothing
about a wheel's speed, and the check that rests on them cannot name a wheel. The plant has no
ABS: at 0.8-0.9 g its rear wheels reach the peak and one may lock (measured, fault-free,
vehicle 1: their left/right residual reached 0.10 there, five times the limit).

    at_peak   some wheel's share of M ax beyond USE_MAX of its peak; then until every wheel is
              below PEAK_RELEASE (hysteresis: measured, vehicle 2 heavier than its
              calibration, the rear wheels' share went 0.98 -> 0.87-0.94 after the onset of
              the hold and their residual 0.0247 crossed the 0.02 limit)
    follow    through the hold the axle's residual is low-passed on (I_CONS_PEAK, from where
              the held I_CONS stopped), never judged; beyond PENDING_SHARE of G_CONS_LIMIT
              the axle is pending: what rests on its wheels is DEGRADED (``pending``)
    close     one axle pending at the peak makes both pending (the filter couples the wheels:
              RR 10 % off in the hold moved FL's and FR's torques, sent VALID, 120 N m RMS);
              a hold that ends pending starts the settling period (G_SETTLE_CYCLES of every
              estimate DEGRADED: FL and RL swapped, the swap read as nothing once coasting
              while the filter settled from what it took in the hold, and the VALID torques'
              RMS error grew 31 -> 49 N m)
A fault met in the hold is named after it, by the checks themselves (measured, 0.8 g braking
and release, vehicle 1: RR 10 % off at 2.0 s, named at 2.55 s, as the hold ended).
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.integrity_slots import I_CONS, I_CONS_PEAK, I_PEAK_HELD
from vecu.ecu.runtime.pending import PEND_AXLE, PENDING_SHARE, mark
from vecu.ecu.runtime.residual import lowpass
from vecu.ecu.runtime.slips import PEAK_RELEASE, USE_MAX
from vecu.ecu.runtime.slots import (
    C_CYCLES,
    C_PENDING,
    C_SETTLE_UNTIL,
    G_CONS_LIMIT,
    G_SETTLE_CYCLES,
)

BOTH = PEND_AXLE | (PEND_AXLE << 1)


@kernel
def at_peak(x, use: float) -> bool:
    """A wheel works near its tire's peak (``use``: ``slips.expected_slips``' largest share)."""
    return use > (PEAK_RELEASE if x[ob.X_INTEG + I_PEAK_HELD] > 0.0 else USE_MAX)


@kernel
def follow(x, c, cfg, axle: int, d: float, a: float, flagged: bool) -> None:
    """One cycle of the hold for ``axle``: its residual ``d`` [-] low-passed (weight ``a``) on,
    the axle pending beyond PENDING_SHARE of the limit unless one of its wheels is named."""
    g = ob.X_INTEG
    if x[g + I_PEAK_HELD] == 0.0:  # the hold's first cycle
        x[g + I_CONS_PEAK + axle] = x[g + I_CONS + axle]
    lowpass(x, g + I_CONS_PEAK + axle, d, a)
    if not flagged:
        mark(c, PEND_AXLE << axle, abs(x[g + I_CONS_PEAK + axle]) / cfg[G_CONS_LIMIT])


@kernel
def close(x, c, cfg, peak: bool) -> None:
    """After the axles' checks of the cycle: both axles pending, or settling (docstring)."""
    g = ob.X_INTEG
    if peak and c[C_PENDING] & BOTH:
        c[C_PENDING] |= BOTH
    if x[g + I_PEAK_HELD] > 0.0 and not peak:
        left = max(abs(x[g + I_CONS_PEAK]), abs(x[g + I_CONS_PEAK + 1]))
        if left > PENDING_SHARE * cfg[G_CONS_LIMIT]:
            c[C_SETTLE_UNTIL] = c[C_CYCLES] + np.int64(cfg[G_SETTLE_CYCLES])
    x[g + I_PEAK_HELD] = 1.0 if peak else 0.0
