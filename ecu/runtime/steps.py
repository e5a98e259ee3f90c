"""Input steps no car makes in one cycle: held out of the filter, then judged at once.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``), on the held
inputs u of the cycle, before any of them reaches an observer. A sensor that fails by a
step (a sign flipped, a frame from a wrong source, a gain switched) moved the estimates in
the very first cycle: the cross-checks low-pass their residuals (G_X_TAU, FAST_TAU), so
they named it 50-660 ms later, and what was sent VALID meanwhile carried the step
(measured, braking in a turn, vehicle 2, ekf mode: ay's sign flipped at 2 s gave Fy 1020 N
and Fz 510 N off within 20 ms; the steering's sign, Vy 0.25 m/s and Fy 550 N off in 50 ms).

For ay, ax and the front road-wheel angles (the gyro has its own spike stage):
    |raw - last taken| > JUMP       the cycle's value is a step: u gets the last value
                                    taken, at most HOLD_CYCLES in a row (the dependent
                                    estimates DEGRADED meanwhile, C_HELD)
    back within JUMP meanwhile      it was a spike: nothing else happens
    still a step after HOLD_CYCLES  taken, and its cross-check is seeded with the residual of
                                    the step (``SEED_*`` bits returned): judged at once, a
                                    wrong step is out before any observer sees it
JUMP: about 3x the largest change per cycle measured fault-free (every shipped scenario,
vehicles 1 and 2, realistic sensors: ay 0.65 m/s^2, ax 0.78 m/s^2, steering wheel 2.3 deg),
and beyond what a driver or a road does to these signals in 10 ms (a steering wheel at
1500 deg/s; a jerk of 200 m/s^3). Float states in ``x[X_INTEG + I_*]``
(``integrity_slots``), counts in C_INPUT_STEPS.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_STEER_RATIO
from vecu.ecu.runtime.integrity_slots import (
    I_AX_OPPOSITE,
    I_FROZEN_RUN,
    I_LAST,
    I_RG_RAW,
    I_RUN,
    I_RW_FROZEN,
    I_RW_LP,
)
from vecu.ecu.runtime.residual import DT, lowpass
from vecu.ecu.runtime.slots import C_HELD, C_INPUT_STEPS

AY_JUMP = 2.0  # [m/s^2] per cycle
AX_JUMP = 2.5  # [m/s^2] per cycle (a brake onset: 0.78 fault-free)
SWA_JUMP = 0.26  # [rad] of steering-wheel angle per cycle (15 deg: 1500 deg/s)
HOLD_CYCLES = 3  # [cycles] a step held at most this long before it is judged
# A gyro frozen (its reading exactly repeated: a sensor that stopped updating, its frames'
# counter still running) while the wheels' yaw rate moves: out at once, not after the
# cross-check's residual grew beyond its limit (measured, stuck in a braking turn: named
# after 0.61 s, the yaw angle 1.0 deg off meanwhile). A noisy gyro never repeats a reading
# for FROZEN_CYCLES (realistic sensors: 5 LSB of noise); a noise-free one in a steady turn
# does, and then the wheels' yaw rate does not move.
FROZEN_CYCLES = 8  # [samples]
FROZEN_TAU = 0.1  # [s] (the wheels' yaw rate: ~0.03 rad/s of noise a sample, 0.005 after)
FROZEN_DRIFT = 0.02  # [rad/s] how far the wheels' yaw rate moved since the freeze
SEED_AY, SEED_AX, SEED_STEER = 1, 2, 4  # bits: a step taken now, its check seeded
HELD_AY, HELD_AX, HELD_STEER = 1, 2, 4  # bits of C_HELD: held this cycle


@kernel
def prime_steps(u, x) -> None:
    """The first cycle: the inputs as they are are the last taken."""
    g = ob.X_INTEG
    x[g + I_LAST + 0] = u[ob.AY]
    x[g + I_LAST + 1] = u[ob.AX]
    x[g + I_LAST + 2] = u[ob.DELTA + 0]
    x[g + I_LAST + 3] = u[ob.DELTA + 1]
    for k in range(3):
        x[g + I_RUN + k] = 0.0
    x[g + I_AX_OPPOSITE] = 0.0
    x[g + I_RG_RAW] = u[ob.YAW_RATE]
    x[g + I_FROZEN_RUN] = 0.0
    x[g + I_RW_LP] = u[ob.YAW_RATE]
    x[g + I_RW_FROZEN] = u[ob.YAW_RATE]


@kernel
def frozen_gyro(x, raw: float, r_w: float, judged: bool) -> bool:
    """True when the gyro's reading froze while the wheels' yaw rate ``r_w`` [rad/s] moved
    (``judged``: moving, the axles consistent; else only the states follow)."""
    g = ob.X_INTEG
    rw = lowpass(x, g + I_RW_LP, r_w, DT / FROZEN_TAU)
    if raw == x[g + I_RG_RAW]:
        x[g + I_FROZEN_RUN] += 1.0
    else:
        x[g + I_FROZEN_RUN] = 0.0
        x[g + I_RW_FROZEN] = rw
    x[g + I_RG_RAW] = raw
    frozen = x[g + I_FROZEN_RUN] >= FROZEN_CYCLES
    return judged and frozen and abs(rw - x[g + I_RW_FROZEN]) > FROZEN_DRIFT


@kernel
def _one(x, k: int, step: bool) -> int:
    """0: taken; 1: held (a step within HOLD_CYCLES); 2: a step that lasted: taken, seed."""
    g = ob.X_INTEG
    if step and x[g + I_RUN + k] < HOLD_CYCLES:
        x[g + I_RUN + k] += 1.0
        return 1
    x[g + I_RUN + k] = 0.0
    return 2 if step else 0


@kernel
def hold_steps(u, x, p, c) -> int:
    """The module docstring's stage on u; returns the SEED_* bits of the steps taken now."""
    g = ob.X_INTEG
    held = 0
    seed = 0
    swa_jump = SWA_JUMP / max(p[P_STEER_RATIO], 1.0)
    # ay, ax (bits 0, 1 of both masks)
    for k, slot, jump in ((0, ob.AY, AY_JUMP), (1, ob.AX, AX_JUMP)):
        verdict = _one(x, k, abs(u[slot] - x[g + I_LAST + k]) > jump)
        if verdict == 1:
            u[slot] = x[g + I_LAST + k]
            held |= 1 << k
        else:
            x[g + I_LAST + k] = u[slot]
            if verdict == 2:
                seed |= 1 << k
    # the front road-wheel angles (one steering wheel: judged on the left one)
    verdict = _one(x, 2, abs(u[ob.DELTA + 0] - x[g + I_LAST + 2]) > swa_jump)
    if verdict == 1:
        u[ob.DELTA + 0] = x[g + I_LAST + 2]
        u[ob.DELTA + 1] = x[g + I_LAST + 3]
        held |= HELD_STEER
    else:
        x[g + I_LAST + 2] = u[ob.DELTA + 0]
        x[g + I_LAST + 3] = u[ob.DELTA + 1]
        if verdict == 2:
            seed |= SEED_STEER
    if held != 0 and c[C_HELD] == 0:
        c[C_INPUT_STEPS] += 1
    c[C_HELD] = held
    return seed


@kernel
def seed_residual(x, i: int, value: float) -> None:
    """A step taken after its hold: both stages of its residual (crosscheck's ``_judge``,
    slow at x[i], fast at x[i + 1]) start at it, so it is judged in this cycle."""
    x[i] = value
    x[i + 1] = value
