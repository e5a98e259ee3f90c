"""The wheels' common scale (a wrong tire size) and the gyro's, from ay = r v in steady turns.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``). In a steady turn
(dVy/dt = 0) ay = r v exactly, up to the roll's gravity in ay (1 + g k_roll with the vehicle
file's roll gradient, where the IMU reads gravity) and the sensors' offsets (the ekf mode's
learnt ones, else those integrity's straight-driving monitor sees):
    rho = ay / ((1 + g k_roll) r_g v) - 1 = -(the wheels' common scale error) + (the gyro's)
and the wheels' own yaw rate r_w = (r_f + r_r) / 2 tells them apart: r_g / r_w - 1 moves with
the wheels' error the same way and with the gyro's the other way. Low-passed (SCALE_TAU) over
steady turns only; after SCALE_TIME of them:
    |rho| > SCALE_UNSURE          something is off, not named: Vx and the yaw angle DEGRADED
                                  (C_SCALE_UNSURE; a 3 % tire, a loaded car, a 5 % gyro)
    |rho| > max(SCALE_LIMIT + ROLL_UNCERTAINTY (tilt - 1), SCALE_FLOOR)
                                  (what the roll's gravity could be off by on a car
                                  loaded off its calibration; 4.2 % on vehicle 2) a verdict:
      the gyro's scale            where r_g / r_w - 1 says the same error (sign and size,
                                  beyond the wheels' own bias RGW_RESOLVE), up to
                                  GYRO_SCALE_MAX: C_GYRO_SCALE, the gyro out for good
      the wheels' scale           where it moves the same way as rho, up to SCALE_MAX:
                                  XF_SCALE, Vx INVALID; beyond, no tire explains it (the
                                  IMU's gravity or the roll gradient does not fit the car)
Judged only for a calibrated vehicle (an [estimator] section: its roll gradient).

A step of the common scale (``scale_step``): every wheel's speed w R moved the same way
between new wheel frames (at most STEP_SPAN cycles apart), beyond what the car's acceleration
moved it, by more than COMMON_STEP of v plus |ax| DT (a frame's phase: it may be a cycle older
or newer than the ECU's clock says), out of quiet frames before (every wheel within QUIET
of that; not the first frame after an outage). No car makes that: a wheel-speed source or its coding
switched, a tire size changed under the ECU. The scale is then pending (``pending``:
PEND_SCALE; Vx, Vy and the sideslip DEGRADED, no flag) until the check above judged it again
(SCALE_TIME of steady turning after the step, rho within STEP_RIGHT of the step), or the
wheels stepped back by most of it. A vehicle without a calibration is never judged: its step
pends until the ECU is reset. Measured (multi-body plant, realistic sensors, seed 0, v > 5 m/s):
fault-free, the common step reached at most 0.44 of its limit (the nine shipped scenarios x
vehicles 1 and 2; 0.26 on vehicle 3 with the offsets preset), at a braking to a stop and at
a hard brake's onset; a 3 % step of every wheel read 1.4-1.9x it, in its own cycle, on each
of the integrity bench's ten runs. A scale wrong from the start (a wrong tire size, worn
tires) makes no step: it is left to the check above.

Measured fault-free (shipped scenarios, vehicles 1 and 2, the roll's gravity removed): rho
-0.5 % at worst in the mean, +-1.5 % p5-p95 a sample; with the 'offsets' preset -0.45 %.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_K_PRESENT, P_KS_ROLL_GRAD
from vecu.ecu.observer.ekf_slots import A_LEARN_T, KBAY, KBR, XAUX, XK
from vecu.ecu.observer.ekf_update import L_AFTER
from vecu.ecu.observer.params import P_G, P_RR
from vecu.ecu.runtime.integrity_slots import (
    I_GYRO_OFS,
    I_RGW,
    I_RHO,
    I_RHO_T,
    I_SS_AGE,
    I_SS_LAST,
    I_SS_PREV,
    I_SS_STEP,
    I_SS_T0,
    I_STRAIGHT_T,
)
from vecu.ecu.runtime.pending import PEND_SCALE
from vecu.ecu.runtime.residual import DT, lowpass
from vecu.ecu.runtime.slots import (
    C_AGE,
    C_GYRO_SCALE,
    C_PENDING,
    C_SCALE_UNSURE,
    C_STEPS_PENDING,
    C_XFLAGS,
    G_CONS_VMIN,
    G_MODE,
    G_OFS_MIN_TIME,
    IN_WSF,
    IN_WSR,
)

XF_SCALE = 256  # crosscheck's bit of C_XFLAGS for the wheels' scale
STEADY_DRDT = 0.05  # [rad/s^2] |dr/dt| below which the yaw rate is steady (crosscheck too)
# a 3 % wrong tire size is found after ~0.5 s of steady turning
SCALE_R = 0.08  # [rad/s] |yaw rate| of a turn
SCALE_AX = 1.5  # [m/s^2]
SCALE_AY = 6.0  # [m/s^2] (beyond, the tires' own lateral slip grows)
SCALE_TAU = 0.25  # [s]
SCALE_TIME = 0.5  # [s] steady turning seen before it judges
SCALE_LIMIT = 0.01  # [-] the floor of a verdict's limit, plus ...
ROLL_UNCERTAINTY = 0.2  # [-] ... this share of the roll's gravity in ay (g k_roll): a car
# 10 % heavier than its calibration read rho +2.0 % (campaign of Monte Carlo cars, vehicles 1
# and 2, mass +-10 %, CG height 5 %: the gyro was named, or Vx sent INVALID, on 6 of 33 runs);
# with vehicle 2's 15.8 % of roll gravity the limit is 4.2 %
SCALE_FLOOR = 0.03  # [-] a verdict's limit at least (an IMU without gravity: ideal sensors
# read rho -1.5 % fault-free, braking in turn, vehicle 2; the wheels' scale was named)
SCALE_UNSURE = 0.025  # [-] |rho| beyond: Vx and the yaw angle DEGRADED (a 3 % tire, unnamed)
RGW_RESOLVE = 0.05  # [-] |r_g / r_w - 1| the wheels' yaw rate resolves (their own bias, fault-
# free: -4.5..+0.9 %, vehicles 1 and 2): below, it cannot confirm a gyro scale error
GYRO_SCALE_MAX = 0.5  # [-] a gyro's scale error the check names (the wheels' yaw rate agreeing)
GYRO_AGREE_ABS = 0.05  # [-] rgw and the e rho implies agree within this, plus ...
GYRO_AGREE_REL = 0.1  # [-] ... this share of e (measured, gyro scale -30..+30 %, vehicle 2:
# they differed by 0.015-0.053; the two-track false alarm above, by 0.09)
COMMON_STEP = 0.015  # [-] of v: every wheel's step beyond it (module docstring: fault-free
# at most 0.82 %, so ~1.8x its largest; a 3 % step is seen, a 1 % one is left to the turns)
STEP_SPAN = 2  # [cycles] wheel frames this far apart at most are compared (a late frame)
STEP_RIGHT = 0.5  # [-] rho within this share of the step, judged after it: the turns do not
# show it (measured: a 3 % step of every wheel read rho -2.4 %, vehicle 1, braking in turn;
# fault-free rho is -0.5 % in the mean, +2 % on a car 10 % heavier than its calibration)
STEP_BACK = 0.5  # [-] the wheels stepped back by this share of the step: it went
QUIET = 0.5  # [-] of the limit: the wheels' largest change between the frames before a step
# (a wheel locking in a hard braking ramps over cycles: vehicle 3's rear axle, no ABS, went
# 0.3-0.6 m/s a cycle for 0.2 s; a source that switched steps out of quiet). After cycles
# without the observer (an outage, ``integrity.reprime``) the next frame is not compared: a
# locked wheel's invalid readings coasted vehicle 3's ECU for 90 ms, then 4.4 m/s in a frame)
SCALE_MAX = 0.08  # [-] a tire's scale error is within it; beyond, the IMU's gravity or the roll
# gradient does not fit the car (measured: the two-track plant, which has no roll, gave -13.5 %)


@kernel
def speed_scale(u, x, p, c, cfg, rg, r_f, r_r, v, drdt, held, imu_out, moving) -> bool:
    """In a steady turn ay = r v exactly (dVy/dt = 0), up to the roll's gravity in ay
    (1 + g k_roll, the vehicle file's roll gradient, where the IMU reads gravity): rho = ay /
    ((1 + g k_roll) r_g v) - 1 is minus the wheels' common scale error plus the gyro's. The
    wheels' own yaw rate r_w tells them apart: r_g / r_w - 1 moves with the wheels' error the
    same way and with the gyro's the other way. Beyond SCALE_LIMIT after SCALE_TIME of steady
    turning: the wheels' scale (True; Vx is not right) or the gyro's (its flag, out).
    Judged only for a calibrated vehicle (an [estimator] section: its roll gradient)."""
    g = ob.X_INTEG
    was = (c[C_XFLAGS] & XF_SCALE) != 0
    if p[P_K_PRESENT] != 1.0 or not moving or held or imu_out:
        return was
    r_w = 0.5 * (r_f + r_r)
    steady = (
        abs(rg) > SCALE_R
        and abs(r_w) > SCALE_R
        and drdt < STEADY_DRDT
        and abs(u[ob.AX]) < SCALE_AX
        and abs(u[ob.AY]) < SCALE_AY
    )
    if not steady or x[g + I_STRAIGHT_T] < cfg[G_OFS_MIN_TIME]:
        return was  # (the gyro's and ay's offsets are not known yet: integrity's monitor)
    # the offsets are taken off (0.5 deg/s of gyro offset is 4.6 % of a 0.19 rad/s turn, 0.1
    # m/s^2 of ay 2.6 % of 3.8 m/s^2): the ekf mode's learnt ones, else those integrity's
    # straight-driving monitor sees (noisier: ~0.004 rad/s, 2 % of that turn)
    if cfg[G_MODE] == ob.MODE_EKF and x[XAUX + A_LEARN_T] >= p[L_AFTER]:
        rg = rg - x[XK + KBR]
        ay = u[ob.AY] - x[XK + KBAY]
    else:
        rg = rg - x[g + I_GYRO_OFS]
        ay = u[ob.AY] - x[g + I_GYRO_OFS + 1]
    tilt = 1.0 + p[P_G] * p[P_KS_ROLL_GRAD] * p[P_K_GRAV]
    a = DT / SCALE_TAU
    if x[g + I_RHO_T] == 0.0:
        x[g + I_RHO] = ay / (tilt * rg * v) - 1.0
        x[g + I_RGW] = rg / r_w - 1.0
    x[g + I_RHO_T] += DT
    rho = lowpass(x, g + I_RHO, ay / (tilt * rg * v) - 1.0, a)
    rgw = lowpass(x, g + I_RGW, rg / r_w - 1.0, a)
    if x[g + I_RHO_T] < SCALE_TIME:
        return was
    # beyond SCALE_UNSURE, something is off that ay = r v cannot name yet (a tire, the gyro,
    # or the car off its calibration: Vx and the yaw angle DEGRADED, ``quality``); a verdict
    # needs more than the roll's gravity could be off by (a loaded car, ROLL_UNCERTAINTY)
    c[C_SCALE_UNSURE] = 1 if abs(rho) > SCALE_UNSURE else 0
    limit = max(SCALE_LIMIT + ROLL_UNCERTAINTY * (tilt - 1.0), SCALE_FLOOR)
    if was:
        return abs(rho) > 0.5 * limit
    if abs(rho) <= limit:
        return False
    # a gyro scale error e reads rho = 1 / (1 + e) - 1 and rgw = e (+ the wheels' own bias):
    # the gyro is named where both say the same e, not merely the same sign (measured: the
    # two-track plant, no roll, under an ECU that compensates the roll's gravity, read rho
    # -13.7 % and rgw +1.5..+6.7 % in its braking turn: no gyro error explains both)
    e_rho = -rho / (1.0 + rho)
    agree = abs(rgw - e_rho) <= GYRO_AGREE_ABS + GYRO_AGREE_REL * abs(e_rho)
    # (and only where r_g / r_w says so beyond the wheels' own bias: RGW_RESOLVE)
    resolved = abs(rgw) >= RGW_RESOLVE
    if rho * rgw < 0.0 and agree and resolved and abs(e_rho) <= GYRO_SCALE_MAX:
        c[C_GYRO_SCALE] = 1  # the gyro's scale (the wheels' yaw rate says so too): it is out
        return False
    # the wheels' scale moves r_g / r_w the same way (not yet clear: no verdict yet); beyond
    # SCALE_MAX no tire explains it (the roll's gravity does not fit the car): no verdict
    return rho * rgw > 0.0 and abs(rho) <= SCALE_MAX


@kernel
def frame_change(u, x, p, first: int, n: int, i_prev: int, age: float) -> tuple[float, float]:
    """Wheels ``first`` .. ``first + n - 1``: the part of their change since their speeds at
    x[i_prev + k] (taken ``age`` cycles ago, the car's own acceleration u's ax taken off) that
    they all share, one way or the other [m/s] (0 if they moved apart), and the largest change
    of one [m/s]; their speeds w R are stored there for the next frame. Of ``scale_step`` and
    ``axlestep``."""
    lo, hi = 1e30, -1e30
    for k in range(first, first + n):
        vk = u[ob.OMEGA + k] * p[P_RR + k]
        d = vk - x[i_prev + k] - u[ob.AX] * DT * age
        lo, hi = min(lo, d), max(hi, d)
        x[i_prev + k] = vk
    common = lo if lo > 0.0 else (hi if hi < 0.0 else 0.0)
    return common, max(abs(lo), abs(hi))


@kernel
def scale_step(u, x, p, c, cfg, moving: bool) -> None:
    """Every wheel stepped the same way since its last new frames (at most STEP_SPAN cycles
    ago) beyond COMMON_STEP of v, the car's own acceleration taken off: the scale pending
    (PEND_SCALE) until ``speed_scale`` judged it again (rho within STEP_RIGHT of it), or the wheels
    stepped back (module docstring)."""
    g = ob.X_INTEG
    age = x[g + I_SS_AGE]
    if c[C_AGE + IN_WSF] != 0 or c[C_AGE + IN_WSR] != 0:  # no new frames of both: later
        if age > 0.0:
            x[g + I_SS_AGE] = age + 1.0
        return
    common, largest = frame_change(u, x, p, 0, 4, g + I_SS_PREV, age)
    v = 0.25 * (
        x[g + I_SS_PREV] + x[g + I_SS_PREV + 1] + x[g + I_SS_PREV + 2] + x[g + I_SS_PREV + 3]
    )
    before = x[g + I_SS_LAST]
    x[g + I_SS_LAST] = largest
    seen = 0.0 < age <= STEP_SPAN and moving and v > cfg[G_CONS_VMIN]
    x[g + I_SS_AGE] = 1.0 if moving else 0.0
    step = x[g + I_SS_STEP]
    if seen:
        rel = common / v  # (every wheel the same way)
        limit = COMMON_STEP * v + abs(u[ob.AX]) * DT
        if step != 0.0 and rel * step < 0.0 and abs(rel) > STEP_BACK * abs(step):
            step = 0.0  # stepped back: it went
        elif abs(common) > limit and before < QUIET * limit:  # out of quiet: a step
            if step == 0.0:
                c[C_STEPS_PENDING] += 1
            step = rel
            x[g + I_SS_T0] = x[g + I_RHO_T]
    # judged again after the step: the turns do not show it (rho reads minus the wheels' error)
    judged = x[g + I_RHO_T] >= x[g + I_SS_T0] + SCALE_TIME
    if step != 0.0 and judged and abs(x[g + I_RHO]) <= STEP_RIGHT * abs(step):
        step = 0.0
    x[g + I_SS_STEP] = step
    if step != 0.0:
        c[C_PENDING] |= PEND_SCALE
