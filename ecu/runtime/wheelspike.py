"""Wheel-speed spikes against the observer's prediction (every mode).

Part of the wheels' integrity monitor (``integrity.check_wheels``, first of its stages): a
wheel speed further than G_SPIKE_ABS + G_SPIKE_REL w from the observer's prediction w^ (x[W],
every mode keeps it) is replaced by the prediction (zero innovation: T^ and the forces hold),
at most G_SPIKE_MAX samples in a row (a longer run is a real change and is taken; the run stays
spent until the observer follows); the wheel stays flagged SPIKE for G_SPIKE_FLAG cycles
(``quality``). Counts in C_SPIKES, the run in C_SPIKE_RUN.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.crosscheck import OUT_SPIKE
from vecu.ecu.runtime.slots import (
    C_CYCLES,
    C_SPIKE_RUN,
    C_SPIKE_UNTIL,
    C_SPIKES,
    G_SPIKE_ABS,
    G_SPIKE_FLAG,
    G_SPIKE_MAX,
    G_SPIKE_REL,
)


@kernel
def wheel_spikes(u, x, c, cfg) -> int:
    """Wheel-speed spikes against the observer's prediction (module docstring); returns the
    ekf's A_OUT bits of the wheels replaced (the ekf counts them as gated samples)."""
    spiked = 0
    cyc = c[C_CYCLES]
    for k in range(4):
        pred = x[ob.W + k]
        w = u[ob.OMEGA + k]
        gate = cfg[G_SPIKE_ABS] + cfg[G_SPIKE_REL] * abs(pred)
        if abs(w - pred) <= gate:
            c[C_SPIKE_RUN + k] = 0
        elif c[C_SPIKE_RUN + k] < cfg[G_SPIKE_MAX]:
            u[ob.OMEGA + k] = pred
            c[C_SPIKES + k] += 1
            c[C_SPIKE_RUN + k] += 1
            c[C_SPIKE_UNTIL + k] = cyc + int(cfg[G_SPIKE_FLAG])
            spiked |= 1 << (OUT_SPIKE + k)
        # else: a step that lasts is taken, and the run stays spent until the observer follows
        # (the ekf's gate may refuse it once more: replaced, replaced, gated, taken)
    return spiked
