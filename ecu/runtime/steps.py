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
1500 deg/s; a jerk of 200 m/s^3).

A smaller step is taken at once, as a car could nearly make it, but it is not yet explained:
its cross-check's residual (ay - r v, ax - dv/dt, the gyro's against the wheels' yaw rate) is
low-passed and names a 1 m/s^2 offset 0.4-2 s later, while the loads and the torques follow it
within 0.1 s (measured, ekf, vehicle 1, accelerating in a turn: ay's 1 m/s^2 step at 2 s moved
the loads 42 daN, sent VALID until ACCEL_FAULT at 2.45 s; the transient allowance of ay's
limit, 0.4 v |dr/dt|, was 1.2 m/s^2 there). So a step in a cycle
    of the gyro beyond STEP_GYRO        its check: against the rear axle's yaw rate
    of ay - r v beyond STEP_AY_RES      (ay moves with r v in a manoeuvre: its residual
                                        changes less than ay itself, and a step of ay on the
                                        slope of a sine with dwell is seen whole)
    of ax beyond STEP_AX, or beyond STEP_AX_QUIET between two quiet cycles
is remembered with its check's residual before it (``step_seen``) and keeps that check
pending (``pending``: the estimates resting on the sensor DEGRADED, no flag) until the check
names the sensor, or the step went back (the signal stepped back by most of it in a cycle: a
spike), or the residual is back within half the step of where it was, STEP_SETTLE cycles on
and while quiet (a brake onset that dv/dt caught up with; ay's and the gyro's residuals move
in a transient, so only with |dr/dt| below EVIDENCE_DRDT, and against their quiet level if
the step came in a transient: measured, a sine with dwell's 0.8 m/s^2 of transient residual
fell away under a 1 m/s^2 ay offset, which read as "back"), or the car stops
(``step_pending``); counted in C_STEPS_PENDING. A smaller step than these, or a drift, is
left to the residuals' limits. Float states in ``x[X_INTEG + I_*]`` (``integrity_slots``),
counts in C_INPUT_STEPS.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_STEER_RATIO
from vecu.ecu.runtime.integrity_slots import (
    I_AX_DZ,
    I_AX_OPPOSITE,
    I_FROZEN_RUN,
    I_LAST,
    I_OFS,
    I_RG_RAW,
    I_RUN,
    I_RW_FROZEN,
    I_RW_LP,
    I_STEP_AGE,
    I_STEP_DZ,
    I_STEP_PRE,
    I_STEP_RES,
)
from vecu.ecu.runtime.pending import mark
from vecu.ecu.runtime.residual import DT, lowpass
from vecu.ecu.runtime.slots import C_HELD, C_INPUT_STEPS, C_STEPS_PENDING

AY_JUMP = 2.0  # [m/s^2] per cycle
AX_JUMP = 2.5  # [m/s^2] per cycle (a brake onset: 0.78 fault-free)
SWA_JUMP = 0.26  # [rad] of steering-wheel angle per cycle (15 deg: 1500 deg/s)
HOLD_CYCLES = 3  # [cycles] a step held at most this long before it is judged
# the largest change of ax in a cycle measured fault-free while moving (every shipped
# scenario, vehicles 1-3, realistic sensors): 0.89 m/s^2 (the last cycles of a 0.86 g stop,
# vehicle 1; 0.78 at a brake onset); vehicle 3's 1.5-2.2 at a hard stop come from its
# plant's non-physical (negative) loads there
STEP_AX = 0.9  # [m/s^2] per cycle
# a smaller change of ax in a cycle between two quiet ones (each below AX_QUIET) is a step of
# the sensor too: a brake or throttle ramps over cycles (measured fault-free, every shipped
# scenario, vehicles 1 and 2, realistic sensors: at most 0.20 m/s^2 between quiet cycles,
# while a brake onset changes ax by up to 0.59 in the cycle after a quiet one; vehicle 3's 0.97
# and 4.2 where its plant unloads a wheel). An IMU turned by 5 deg in a turn at 2 s stepped ax
# by 0.37-0.54 m/s^2 so (a sine with dwell, an accelerating turn), and 40-100 N m of torque
# error went out VALID until the mounting-yaw fit held (``imuyaw``). Judged a cycle late (the
# cycle after must be quiet too), then pending as a step of STEP_AX is.
STEP_AX_QUIET = 0.3  # [m/s^2]
AX_QUIET = 0.1  # [m/s^2]
# ay - r v (the gyro's r, the wheels' mean v) changed at most 0.37 m/s^2 in a cycle, fault-free
# (the same runs, vehicles 1 and 2; vehicle 3's 0.7-2.7 where its plant spins or unloads a wheel)
STEP_AY_RES = 0.6  # [m/s^2] per cycle
# the gyro changed at most 0.024 rad/s in a cycle (a sine with dwell's 2.4 rad/s^2, vehicles
# 1-3): beyond 4 rad/s^2 it is a step of the sensor (its spike stage takes 0.2 rad/s at once)
STEP_GYRO = 0.04  # [rad/s] per cycle
STEP_SETTLE = 5  # [cycles] (~2 FAST_TAU: a lasting step's fast residual is 80 % of it)
STEP_RETURN = 0.75  # [-] of the step, back in a cycle: it went (beyond a transient's 0.37)
# A gyro frozen (its reading exactly repeated: a sensor that stopped updating, its frames'
# counter still running) while the wheels' yaw rate moves: out at once, not after the
# cross-check's residual grew beyond its limit (measured, stuck in a braking turn: named
# after 0.61 s, the yaw angle 1.0 deg off meanwhile). A noisy gyro never repeats a reading
# for FROZEN_CYCLES (realistic sensors: 5 LSB of noise); a noise-free one in a steady turn
# does, and then the wheels' yaw rate does not move.
FROZEN_CYCLES = 8  # [samples]
FROZEN_TAU = 0.1  # [s] (the wheels' yaw rate: ~0.03 rad/s of noise a sample, 0.005 after)
FROZEN_DRIFT = 0.02  # [rad/s] how far the wheels' yaw rate moved since the freeze
FROZEN_DRIFT_HELD = 0.1  # [rad/s] the same while the wheels' checks hold (a wheel near
# lifting or at its tire's peak: its speed says less of the yaw rate, so it must say more;
# measured: stuck at 2 s in vehicle 1's sine with dwell, ay 9-10 m/s^2, the wheels' yaw rate
# moved 0.10-0.22 rad/s away from the frozen reading and the gyro was named only at 0.85 s,
# its yaw angle 3.9 deg off by then)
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
    x[g + I_AX_DZ] = AX_JUMP  # (no quiet cycle before the first)
    x[g + I_AX_DZ + 1] = AX_JUMP
    for k in range(3):
        x[g + I_STEP_DZ + k] = 0.0
        x[g + I_STEP_AGE + k] = 0.0
    x[g + I_STEP_RES] = 0.0
    x[g + I_STEP_RES + 1] = u[ob.YAW_RATE]
    x[g + I_RG_RAW] = u[ob.YAW_RATE]
    x[g + I_FROZEN_RUN] = 0.0
    x[g + I_RW_LP] = u[ob.YAW_RATE]
    x[g + I_RW_FROZEN] = u[ob.YAW_RATE]


@kernel
def frozen_gyro(x, raw: float, r_w: float, judged: bool, held: bool) -> bool:
    """True when the gyro's reading froze while the wheels' yaw rate ``r_w`` [rad/s] moved
    (``judged``: moving, the axles consistent: beyond FROZEN_DRIFT; ``held``: moving, the
    axles consistent, the wheels' checks holding: beyond FROZEN_DRIFT_HELD; else only the
    states follow)."""
    g = ob.X_INTEG
    rw = lowpass(x, g + I_RW_LP, r_w, DT / FROZEN_TAU)
    if raw == x[g + I_RG_RAW]:
        x[g + I_FROZEN_RUN] += 1.0
    else:
        x[g + I_FROZEN_RUN] = 0.0
        x[g + I_RW_FROZEN] = rw
    x[g + I_RG_RAW] = raw
    if x[g + I_FROZEN_RUN] < FROZEN_CYCLES:
        return False
    drift = abs(rw - x[g + I_RW_FROZEN])
    return (judged and drift > FROZEN_DRIFT) or (held and drift > FROZEN_DRIFT_HELD)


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
        dz = u[slot] - x[g + I_LAST + k]
        verdict = _one(x, k, abs(dz) > jump)
        if verdict == 1:
            u[slot] = x[g + I_LAST + k]
            held |= 1 << k
        else:
            x[g + I_LAST + k] = u[slot]
            if verdict == 2:
                seed |= 1 << k
            if k == 1 and (verdict == 2 or abs(dz) > STEP_AX):  # (module docstring)
                _new_step(x, c, 1, dz)
            if k == 1:
                _quiet_step(x, c, dz if verdict == 0 else AX_JUMP)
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
def _quiet_step(x, c, dz: float) -> None:
    """ax's change of the previous cycle beyond STEP_AX_QUIET (and within STEP_AX, which is
    judged in its own cycle), with the changes before and after it quiet: a step not yet
    explained (``dz`` [m/s^2] this cycle's change; a held or seeded cycle is never quiet)."""
    g = ob.X_INTEG
    d1 = x[g + I_AX_DZ]
    d2 = x[g + I_AX_DZ + 1]
    x[g + I_AX_DZ + 1] = d1
    x[g + I_AX_DZ] = dz
    if STEP_AX_QUIET < abs(d1) <= STEP_AX and abs(d2) < AX_QUIET and abs(dz) < AX_QUIET:
        _new_step(x, c, 1, d1)


@kernel
def seed_residual(x, i: int, value: float) -> None:
    """A step taken after its hold: both stages of its residual (crosscheck's ``_judge``,
    slow at x[i], fast at x[i + 1]) start at it, so it is judged in this cycle."""
    x[i] = value
    x[i + 1] = value


@kernel
def _new_step(x, c, k: int, dz: float) -> None:
    """A step of ``dz`` taken this cycle, not yet explained: ay's residual (k 0), ax (k 1) or
    the gyro (k 2)."""
    g = ob.X_INTEG
    if x[g + I_STEP_DZ + k] == 0.0:
        c[C_STEPS_PENDING] += 1
    x[g + I_STEP_DZ + k] = dz
    x[g + I_STEP_AGE + k] = 0.0


@kernel
def _value_step(x, c, k: int, j: int, value: float, primed: bool, limit: float) -> None:
    """Step k's signal this cycle (its last value at x[g + I_STEP_RES + j]): a change beyond
    ``limit`` is not yet explained, one back by STEP_RETURN of a step pending went
    (``primed``: the previous cycle's value is there to compare)."""
    g = ob.X_INTEG
    d = value - x[g + I_STEP_RES + j]
    x[g + I_STEP_RES + j] = value
    if not primed:
        return
    dz = x[g + I_STEP_DZ + k]
    if dz != 0.0 and d * dz < 0.0 and abs(d) > STEP_RETURN * abs(dz):
        x[g + I_STEP_DZ + k] = 0.0  # a spike: it went
    elif abs(d) > limit:
        _new_step(x, c, k, d)


@kernel
def ay_residual_step(x, c, res: float, primed: bool, gyro_out: bool) -> None:
    """ay - r v of this cycle [m/s^2] (``_value_step``, STEP_AY_RES). Not while the gyro is
    out (or in the cycle it goes out or back): r is then the wheels' yaw rate, whose noise
    (~0.03 rad/s a sample) times v steps the residual beyond STEP_AY_RES (measured, a 5 deg/s
    gyro offset named in a braking turn: 73 steps, the loads DEGRADED on 40 % of the cycles)."""
    if gyro_out:
        x[ob.X_INTEG + I_STEP_RES] = res
        x[ob.X_INTEG + I_STEP_DZ] = 0.0
        return
    _value_step(x, c, 0, 0, res, primed, STEP_AY_RES)


@kernel
def gyro_step(x, c, rg: float, primed: bool) -> None:
    """The gyro's yaw rate taken this cycle [rad/s] (``_value_step``, STEP_GYRO)."""
    _value_step(x, c, 2, 1, rg, primed, STEP_GYRO)


@kernel
def step_seen(x, k: int, i: int, quiet: bool, level: float) -> None:
    """Before ay's (k 0), ax's (k 1) or the gyro's (k 2) check updates its residual (slow x[i],
    fast x[i + 1]): a step taken this cycle remembers where the residual was, if ``quiet``,
    else its quiet ``level`` (module docstring)."""
    g = ob.X_INTEG
    if x[g + I_STEP_DZ + k] != 0.0 and x[g + I_STEP_AGE + k] == 0.0:
        x[g + I_STEP_PRE + k] = x[i] if quiet else level
        x[g + I_STEP_AGE + k] = 1.0


@kernel
def step_pending(x, c, k: int, i: int, named: bool, moving: bool, quiet: bool, bit: int) -> None:
    """After the check: a step not yet explained keeps it pending (``bit`` of C_PENDING) until
    the sensor is ``named``, the fast residual x[i + 1] is back within half of it STEP_SETTLE
    cycles on while ``quiet``, or the car is not ``moving`` (module docstring)."""
    g = ob.X_INTEG
    dz = x[g + I_STEP_DZ + k]
    if dz == 0.0:
        return
    age = x[g + I_STEP_AGE + k]
    pre = x[g + I_STEP_PRE + k]
    back = quiet and age > STEP_SETTLE and abs(x[i + 1] - pre) < 0.5 * abs(dz)
    if named or back or not moving:
        x[g + I_STEP_DZ + k] = 0.0
        return
    x[g + I_STEP_AGE + k] = age + 1.0
    mark(c, bit, 1.0)


@kernel
def idle_step(x, c, k: int, i: int, moving: bool, bit: int) -> None:
    """A cycle in which step k's check is not judged (at the limit, not moving, an axle
    inconsistent): a step stays pending against its quiet level (the offset the straight
    driving monitor sees, ``x[g + I_OFS + (k + 1) % 3]``), and goes when the car stops."""
    g = ob.X_INTEG
    step_seen(x, k, i, False, x[g + I_OFS + (k + 1) % 3])
    step_pending(x, c, k, i, False, moving, False, bit)
