"""A wheel-speed sensor whose reading froze while the car's speed changed: out at once.

Part of the wheels' checks (``ecu.runtime.integrity.check_wheels``), on the held inputs u of
the cycle. A sensor that stopped updating while its frames still come (an ABS unit repeating
its last value, a stuck tooth counter) reads exactly the same raw value sample after sample.
The axles' left/right consistency sees it only once the car's speed moved away from it by
more than its limits (measured: FL stuck at 2 s, vehicles 1 and 2, ekf mode: named after 0.4-3 s,
Vx 0.2 m/s and Fx 0.57 relative off, sent VALID meanwhile).

    frozen    the wheel's decoded speed [rad/s] exactly repeated over FROZEN_W_SAMPLES fresh
              samples (a cycle with no new frame of its message neither counts nor breaks the
              run: a slow sender or a lost frame holds u)
    moved     each of the other three wheels' speeds [m/s] moved the same way by more than
              FROZEN_W_DRIFT since the run began: the car's speed changed. A yaw transient
              moves the left and right wheels opposite ways (the frozen wheel's side may
              rightly stand still: noise-free sensors read so in a ramp steer), so it is no
              evidence
    noisy     the wheel's readings changed from sample to sample before the run began: the
              share of repeated fresh samples, low-passed over FROZEN_W_RATE_TAU, was below
              FROZEN_W_NOISY when the run began. A noise-free sensor (the plant's 'ideal'
              preset) repeats its LSB whenever its speed changes by less than one: it holds
              a value while the others move 5 LSB (measured: ramp steer, vehicle 2, the inner
              rear wheel), so a repeat is no evidence there and it is not judged
A frozen wheel that moved is named INCONSISTENT by ``integrity`` (taken out; its estimates
INVALID) until its reading changes and the consistency check clears it. A working sensor
cannot repeat a reading while the speed changes: its LSB is 0.01 rad/s (3 mm/s at the rim),
FROZEN_W_DRIFT is 5 of them. At a constant speed a frozen wheel reads right and is not named.
Float states in ``x[X_INTEG + I_WF_*]`` (``integrity_slots``).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_RR
from vecu.ecu.runtime.integrity_slots import (
    I_WF_LAST,
    I_WF_RATE,
    I_WF_RATE0,
    I_WF_RUN,
    I_WF_V0,
)
from vecu.ecu.runtime.residual import DT
from vecu.ecu.runtime.slots import C_AGE, IN_WSF, IN_WSR
from vecu.ecu.runtime.speedscale import lowpass

FROZEN_W_SAMPLES = 5  # [samples] the same raw value in a row (50 ms at the ABS's 100 Hz)
FROZEN_W_DRIFT = 0.015  # [m/s] each other wheel moved since (at 1 m/s^2: 15 ms)
FROZEN_W_RATE_TAU = 2.0  # [s]
FROZEN_W_NOISY = 0.05  # [-] (realistic sensors, fault-free: ~0; noise-free ones 0.3-1)


@kernel
def _take_sample(u, x, p, k: int) -> None:
    """Wheel k's new sample: a repeat lengthens the run; a change ends it and starts the next
    (the share of repeats then, and the four wheels' speeds then, are the run's start)."""
    g = ob.X_INTEG
    repeated = u[ob.OMEGA + k] == x[g + I_WF_LAST + k]
    lowpass(x, g + I_WF_RATE + k, 1.0 if repeated else 0.0, DT / FROZEN_W_RATE_TAU)
    if repeated:
        x[g + I_WF_RUN + k] += 1.0
        return
    x[g + I_WF_RUN + k] = 0.0
    x[g + I_WF_LAST + k] = u[ob.OMEGA + k]
    x[g + I_WF_RATE0 + k] = x[g + I_WF_RATE + k]
    v0 = g + I_WF_V0 + 4 * k
    for j in range(4):
        x[v0 + j] = u[ob.OMEGA + j] * p[P_RR + j]


@kernel
def frozen_wheels(u, x, p, c) -> int:
    """Bit k set: wheel k's reading froze while the others' speed moved (module docstring)."""
    g = ob.X_INTEG
    bits = 0
    for k in range(4):
        if c[C_AGE + (IN_WSF if k < 2 else IN_WSR)] == 0:  # a new frame (else u held: no sample)
            _take_sample(u, x, p, k)
        if x[g + I_WF_RUN + k] < FROZEN_W_SAMPLES - 1 or x[g + I_WF_RATE0 + k] > FROZEN_W_NOISY:
            continue
        v0 = g + I_WF_V0 + 4 * k
        up = 0
        down = 0
        for j in range(4):
            if j != k:
                dv = u[ob.OMEGA + j] * p[P_RR + j] - x[v0 + j]
                up += 1 if dv > FROZEN_W_DRIFT else 0
                down += 1 if dv < -FROZEN_W_DRIFT else 0
        if up == 3 or down == 3:
            bits |= 1 << k
    return bits
