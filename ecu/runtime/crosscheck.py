"""Analytical redundancy between the sensors: when two disagree, which one is wrong.

Runs inside the compiled cycle, in ``integrity.check_wheels`` between the wheel-spike stage
and the axles' left/right consistency, on the held inputs u of the cycle (every mode). Each
sensor is compared with what the others imply, low-passed over G_X_TAU:
    wheel yaw rates   r_f = (v_FR - v_FL) / (2 E_F cos d),  r_r = (v_RR - v_RL) / (2 E_R),
                      v_k = w_k R_k / (1 + s_k) with the expected slips s_k of the axles'
                      shares of M ax (``integrity._expected_slips``)
    steps             ay, ax and the steering: a change no car makes in a cycle is held, then
                      its residual below judged at once (``steps``)
    gyro spike        |r_g - r_last| > G_GYRO_JUMP in one cycle (a car's yaw acceleration
                      stays below ~5 rad/s^2: 0.05 rad/s a cycle): replaced by r_last, at most
                      G_SPIKE_MAX samples in a row (a longer step is taken, and judged below)
    gyro              both axles' r_f and r_r agree with each other and both disagree with
                      r_g, the same way, by more than
                          lim_g = G_GYRO_LIMIT + 0.1 |r| + 0.6 max(0, a / g - 0.4) + 0.1 |dr/dt|
                      (a: the resultant acceleration; slips and track effects grow with it):
                      the gyro is out (u's yaw rate := the wheels'), flagged GYRO_FAULT;
                      so it is at once when its reading froze while the wheels' yaw rate
                      moved (``steps.frozen_gyro``)
    ay                ay - r v beyond G_AY_LIMIT + 0.3 max(|r v|, |ay|) + 0.3 v |dr/dt|
                      (dVy/dt and the roll's gravity are in the allowance); on a calibrated
                      vehicle ay / (1 + g k_roll) - r v beyond ROLL_KNOWN_FLOOR + 0.15 max(..)
                      + 0.4 v |dr/dt| (the roll's gravity removed): ay is out (u's ay := what
                      it would read of r v), flagged ACCEL_FAULT; in steady turns an offset
                      the transient allowance lets through (``aysteady``), the same way
    ax                ax - dv/dt (the wheels' median, low-passed; a step of it is not taken)
                      beyond G_AX_LIMIT + 0.3 |ax|:
                      ax is out (u's ax := dv/dt), flagged ACCEL_FAULT; ax and dv/dt of
                      opposite signs (AX_OPPOSITE_*): held out at once, named if it lasts;
                      named by the wheels' consistency too (``integrity``: an axle that only
                      ax makes disagree), then out until a speed change shows it within
                      AX_WHEELS_CLEAR of dv/dt
                      (ay and ax are judged only below LIMIT_HANDLING of |r v| and |dv/dt|:
                      at the friction limit the kinematics do not hold)
    steering          d - L r / v beyond
                          lim_d = G_STEER_LIMIT + 0.5 |L r / v| + 0.003 |ay| + 0.03 |dr/dt|
                      (the understeer of a car up to 0.003 rad per m/s^2): a flipped sign or
                      a gross scale (seen in a turn); the steering is out (u's angles := L r /
                      v), flagged STEER_FAULT. While straight and steady (|r| < STRAIGHT_R less
                      the gyro offset integrity's monitor sees, |ay| < STRAIGHT_AY) its zero
                      offset is learnt (STEER_OFS_TAU, from its first sample) and, beyond
                      STEER_OFS_MIN, taken off the road-wheel angles up to G_OFS_STEER; beyond
                      that, STEER_FAULT. Until it is known the ekf mode learns no offset.
    speed scale       every wheel off by one scale, or the gyro's scale, from ay = r v in
                      steady turns (``speedscale.speed_scale``): Vx INVALID, or the gyro out
Each residual is judged twice (``_judge``): low-passed over G_X_TAU against its limit, and
over FAST_TAU against FAST_FACTOR times it (a gross fault is out within a cycle or two). The
limits are ~1.4-2x the largest residual measured on the shipped scenarios x vehicles 1 and 2
(realistic sensors, fault-free: slow lim_g 0.50, ay 0.74, steering 0.56; fast 0.47, 0.25, 0.20
and ax 0.74 of theirs). A flag clears only on evidence: the residual below half of both limits
while the sensor is excited (a turn for ay and the steering, a speed change for ax); a gyro
that was out leaves the yaw angle (its integral) lost until the ECU is reset: YAW_LOST.
What cannot be seen here, or not at once (measured on the braking in turn, vehicle 2): a sign
flip of ay below ~1 m/s^2 or of the steering below ~8 deg of steering wheel (no step: the
low-passed residuals, ~5 cycles calibrated); a steering-scale error under ~30 %; a gyro scale
error under ~20 % (the speed-scale check, after 0.5 s of steady turning); an ay offset under
~0.6 + 0.05 |ay| m/s^2 in a turn (``aysteady``: a road's bank reads the same).
The ekf mode takes an input that is out out of its filter (``ekf_slots.A_OUT``), the other
modes run on the substitutes. Float states in ``x[X_INTEG + I_X:]``, flags in C_XFLAGS.
"""

from __future__ import annotations

import math

from common.jit import kernel
from ecu.observer import slots as ob
from ecu.observer.ekf_params import P_K_GRAV, P_K_PRESENT, P_K_SUSP
from ecu.observer.params import P_EF, P_ER, P_G, P_LF, P_LR, P_RR, P_STEER_RATIO
from ecu.runtime.aysteady import I_AYS, N_AYS_STATES, ay_steady
from ecu.runtime.slots import (
    C_CYCLES,
    C_GYRO_SCALE,
    C_GYRO_SPIKE_RUN,
    C_GYRO_SPIKE_UNTIL,
    C_GYRO_SPIKES,
    C_HELD,
    C_INCONSISTENT,
    C_XFLAGS,
    G_AX_LIMIT,
    G_AY_LIMIT,
    G_CONS_VMIN,
    G_GYRO_JUMP,
    G_GYRO_LIMIT,
    G_OFS_STEER,
    G_SPIKE_FLAG,
    G_SPIKE_MAX,
    G_STEER_LIMIT,
    G_X_TAU,
)
from ecu.runtime.speedscale import (
    I_GYRO_OFS,
    STEADY_DRDT,
    XF_SCALE,
    lowpass,
    speed_scale,
)
from ecu.runtime.steps import (
    HELD_AX,
    I_AX_OPPOSITE,
    I_LAST,
    N_STEP_STATES,
    SEED_AX,
    SEED_AY,
    SEED_STEER,
    frozen_gyro,
    hold_steps,
    prime_steps,
    seed_residual,
)
from ecu.runtime.validate import median4

# float states (relative to ob.X_INTEG): after integrity's (0..11) and the quality scratch
I_X = 40
I_R_LAST = I_X + 0  # [rad/s] the last yaw rate taken from the gyro
I_GF = I_X + 1  # [rad/s] 2: r_g - r_f low-passed slow, fast (``_judge``)
I_GR = I_X + 3  # [rad/s] 2: r_g - r_r
I_GFR = I_X + 5  # [rad/s] 2: r_f - r_r
I_AYR = I_X + 7  # [m/s^2] 2: ay - r v
I_AXR = I_X + 9  # [m/s^2] 2: ax - dv/dt
I_DRES = I_X + 11  # [rad] 2: d - L r / v
I_DOFS = I_X + 13  # [rad] learnt zero offset of the road-wheel angle
I_DRDT = I_X + 14  # [rad/s^2] dr/dt of the yaw rate taken, smoothed (``_rate``)
I_R_PREV = I_X + 15  # [rad/s] the yaw rate taken, low-passed (RATE_SMOOTH)
I_V_PREV = I_X + 16  # [m/s] the wheels' median speed of the previous cycle
I_DVDT = I_X + 17  # [m/s^2] low-passed dv/dt of the wheels' median speed
I_PRIMED = I_X + 18  # 1 once the previous-cycle states hold values
I_DOFS_T = I_X + 19  # [s] straight driving seen by the steering-offset learning
I_D_PREV = I_X + 20  # [rad] the front road-wheel angle as measured, low-passed (RATE_SMOOTH)
I_DDT = I_X + 21  # [rad/s] its rate of change, smoothed (``_rate``)
I_RAW = I_X + 22  # 3: this cycle's gyro, ay, ax as measured (spikes removed), before any
# substitute: what ``integrity.check_offsets`` judges
# I_X + 25 .. 27: ecu.runtime.speedscale's (I_RHO, I_RGW, I_RHO_T)
# I_X + 28 .. 39: ecu.runtime.steps's (I_LAST, I_RUN, ...)
I_AY_SUB = I_X + 28 + N_STEP_STATES  # [m/s^2] ay's substitute of the last cycle it was out
I_AX_SUB = I_AY_SUB + 1  # [m/s^2] ax's
N_X_STATES = 30 + N_STEP_STATES + N_AYS_STATES  # aysteady's at the end
assert I_LAST == I_X + 28 and I_AYS == I_AX_SUB + 1 and I_X + N_X_STATES <= ob.N_INTEG

# bits of C_XFLAGS (this cycle); C_XFLAG_CYCLES counts the cycles of each
XF_GYRO_SPIKE = 1
XF_GYRO = 2
XF_AY = 4
XF_AX = 8
XF_STEER = 16
XF_STEER_OFS = 32
XF_YAW_LOST = 64
XF_AXLES = 128  # front and rear axle disagree, which is off not known (``integrity``)
N_XF = 9
XF_NAMES = (
    "gyro_spike",
    "gyro",
    "ay",
    "ax",
    "steer",
    "steer_offset",
    "yaw_lost",
    "front_rear",
    "speed_scale",
)
OUT_GYRO, OUT_AX, OUT_AY = 4, 5, 6  # bits of the ekf's A_OUT beside the wheels' 0..3
OUT_STEER_UNKNOWN = 7  # the steering's zero offset is not learnt yet (the ekf learns none)
OUT_SPIKE = 8  # bits 8..11: wheel k's sample of this cycle was a spike (replaced)
OUT_INPUTS = (1 << OUT_STEER_UNKNOWN) - 1  # the bits of inputs out of the filter (0..6)

DT = 0.01  # [s] ECU cycle
STRAIGHT_R = 0.005  # [rad/s] |yaw rate| below which the steering offset is learnt
STRAIGHT_AY = 0.3  # [m/s^2]
TURN_R = 0.05  # [rad/s] |yaw rate| above which the steering's sign and scale are judged
STEADY_DDELTA = 0.003  # [rad/s] |d delta/dt| (smoothed) below which the steering is steady
FAST_TAU = 0.03  # [s] the fast stage of each residual (a gross fault within a cycle or two) ...
FAST_FACTOR = 2.0  # [-] ... judged against this many times the limit (measured fault-free:
# ay 0.50, steering 0.40, gyro 0.94, ax 1.47 of their limits at FAST_TAU: ax's limit is capped
# by the wheels' own dv/dt, see check_sensors)
# ay against r v on a calibrated vehicle (the roll's gravity removed): measured fault-free, the
# slow residual 0.59 and the fast 0.35 of this limit (sine with dwell, vehicle 1, at the worst);
# a flipped ay at 1 m/s^2 is out within a few cycles (with the uncalibrated limit: never)
ROLL_KNOWN_FLOOR = 0.6  # [m/s^2]
ROLL_KNOWN_REL = 0.15  # [-]
ROLL_KNOWN_DYN = 0.4  # [s]: of v |dr/dt| (dVy/dt in a transient)
AX_SUBSTITUTE_MAX = 15.0  # [m/s^2] the substitute for ax stays a car's
EVIDENCE_AY = 1.5  # [m/s^2] |r v| that shows an ay flag was wrong (or right): a turn
EVIDENCE_DRDT = 0.1  # [rad/s^2] |dr/dt| below which a turn is steady enough to clear a flag
# (a transient's allowance in the limits must not clear one: a flipped ay cleared at a brake)
STEER_OFS_TAU = 0.2  # [s] low-pass of the steering's zero offset (from its first straight sample)
STEER_OFS_MIN = 5e-4  # [rad] of road-wheel angle (~0.5 deg of steering wheel): a smaller learnt
# offset is the car's own straight-ahead angle, which the ekf's model agrees with (measured:
# taking off the 1.7e-4 rad learnt fault-free cost the ekf 0.57 deg of yaw: v d / L leaks into
# its gyro offset)
STEER_OFS_START = 0.05  # [s] straight driving seen before it is taken off the angles: the ekf
# learns its gyro offset only with the steering near zero, and a steering offset it does not
# know leaks into it (measured: 3 deg taken off after 0.2 s still cost 0.6 deg of yaw)
# ax (less the offset the straight-driving monitor sees: a grade it learnt) and the wheels'
# dv/dt of opposite signs, both beyond AX_OPPOSITE_MIN and apart by more than
# AX_OPPOSITE_DIFF: measured fault-free (every cycle of accel_then_brake, vehicles 1 and 2, and
# sine with dwell, vehicle 2), never; at 0.35 and 0.8, 5 cycles of the sine with dwell. A
# braking up a grade of ~10 % the monitor has not learnt yet reads so too (held, DEGRADED).
AX_OPPOSITE_MIN = 0.4  # [m/s^2]
AX_OPPOSITE_DIFF = 0.8  # [m/s^2]
AX_OPPOSITE_CYCLES = 10  # [cycles]
EVIDENCE_AX = 1.0  # [m/s^2] |dv/dt| that shows the same for ax: a speed change
AX_WHEELS_CLEAR = 0.3  # [m/s^2] ax - dv/dt less the learnt offset that clears an ax the
# wheels' consistency named (its own limit's half, 0.75-1 m/s^2, let a 1 m/s^2 offset back in)
I_AX_WHEELS = 94  # 1 while ax is out as named by the wheels' consistency (``integrity``)
RATE_SMOOTH = 0.1  # [s] low-pass of a signal before its rate of change is taken (``_rate``)
DRDT_TAU = 0.05  # [s] low-pass of |dr/dt| (the limits' transient allowance)
LIMIT_HANDLING = 0.8  # [g] |r v| or |dv/dt| beyond: the accelerometers' checks hold (measured:
# sine with dwell, vehicle 2, Monte Carlo cars: at |r v| 0.9 g the inside front wheel spun up
# 11 % in 0.1 s, the wheels' dv/dt read +4.7 m/s^2 and ax, then ay, were flagged on 6 of 24 runs)
DVDT_MAX = 12.0  # [m/s^2] a per-cycle change of the median speed beyond: a step, not taken
DVDT_TAU = 0.1  # [s] low-pass of dv/dt (the ax substitute: ABS ripple differentiated)


@kernel
def _rate(x, i_smooth: int, i_rate: int, value: float) -> float:
    """The rate of change of a noisy signal: low-passed first (RATE_SMOOTH), then its
    difference low-passed (DRDT_TAU); raw differences of the gyro are its noise, ~0.14 rad/s^2
    a cycle, where a steady turn must read below STEADY_DRDT."""
    old = x[i_smooth]
    new = lowpass(x, i_smooth, value, DT / RATE_SMOOTH)
    return lowpass(x, i_rate, (new - old) / DT, DT / DRDT_TAU)


@kernel
def _axle_ok(c, kl: int) -> bool:
    return c[C_INCONSISTENT + kl] == 0 and c[C_INCONSISTENT + kl + 1] == 0


@kernel
def _judge(x, i: int, value: float, a: float, lim: float, was: bool, evidence: bool) -> bool:
    """One residual, slow (x[i], tau G_X_TAU) and fast (x[i + 1], FAST_TAU, FAST_FACTOR x the
    limit): True when it is beyond; once so, until evidence shows it below half of both."""
    slow = lowpass(x, i, value, a)
    fast = lowpass(x, i + 1, value, DT / FAST_TAU)
    if was:
        return not (evidence and abs(slow) < 0.5 * lim and abs(fast) < 0.5 * FAST_FACTOR * lim)
    return abs(slow) > lim or abs(fast) > FAST_FACTOR * lim


@kernel
def check_sensors(u, x, p, c, cfg, slips, held: bool) -> int:
    """The cross-checks of the module docstring; substitutes in u; returns the ekf's A_OUT bits
    for the gyro and the accelerometers (the wheels' are set by the consistency stage)."""
    g = ob.X_INTEG
    cyc = c[C_CYCLES]
    flags_prev = c[C_XFLAGS]
    flags = flags_prev & XF_YAW_LOST
    out = 0
    vk0 = u[ob.OMEGA + 0] * p[P_RR + 0] / (1.0 + slips[0])
    vk1 = u[ob.OMEGA + 1] * p[P_RR + 1] / (1.0 + slips[1])
    vk2 = u[ob.OMEGA + 2] * p[P_RR + 2] / (1.0 + slips[2])
    vk3 = u[ob.OMEGA + 3] * p[P_RR + 3] / (1.0 + slips[3])
    v = 0.25 * (vk0 + vk1 + vk2 + vk3)
    cd = math.cos(u[ob.DELTA])
    r_f = (vk1 - vk0) / (2.0 * p[P_EF] * cd)
    r_r = (vk3 - vk2) / (2.0 * p[P_ER])
    # the wheels' own speeds' median: ax's reference (its dv/dt, below; not slip-corrected)
    v_med = median4(
        u[ob.OMEGA + 0] * p[P_RR + 0], u[ob.OMEGA + 1] * p[P_RR + 1],
        u[ob.OMEGA + 2] * p[P_RR + 2], u[ob.OMEGA + 3] * p[P_RR + 3],
    )  # fmt: skip
    if x[g + I_PRIMED] == 0.0:
        x[g + I_R_LAST] = u[ob.YAW_RATE]
        x[g + I_R_PREV] = u[ob.YAW_RATE]
        x[g + I_D_PREV] = u[ob.DELTA]
        x[g + I_DRDT] = 0.0
        x[g + I_DDT] = 0.0
        x[g + I_V_PREV] = v_med
        x[g + I_DVDT] = u[ob.AX]
        prime_steps(u, x)
        x[g + I_PRIMED] = 1.0
    # a step no car makes in one cycle: held, then judged at once (``steps``)
    seed = hold_steps(u, x, p, c)
    a = DT / cfg[G_X_TAU]
    moving = abs(v) >= cfg[G_CONS_VMIN]
    x[g + I_RAW + 1] = u[ob.AY]
    x[g + I_RAW + 2] = u[ob.AX]
    # --- gyro spike: a jump no car's yaw can make in one cycle
    rg = u[ob.YAW_RATE]
    if abs(rg - x[g + I_R_LAST]) > cfg[G_GYRO_JUMP] and c[C_GYRO_SPIKE_RUN] < cfg[G_SPIKE_MAX]:
        rg = x[g + I_R_LAST]
        u[ob.YAW_RATE] = rg
        c[C_GYRO_SPIKES] += 1
        c[C_GYRO_SPIKE_RUN] += 1
        c[C_GYRO_SPIKE_UNTIL] = cyc + int(cfg[G_SPIKE_FLAG])
    else:
        c[C_GYRO_SPIKE_RUN] = 0
        x[g + I_R_LAST] = rg
    x[g + I_RAW] = rg
    if cyc < c[C_GYRO_SPIKE_UNTIL]:
        flags |= XF_GYRO_SPIKE
    # --- gyro against the two axles' wheel yaw rates (both must agree with each other)
    acc = math.sqrt(u[ob.AX] * u[ob.AX] + u[ob.AY] * u[ob.AY]) / p[P_G]
    drdt = abs(x[g + I_DRDT])
    judged = moving and not held and _axle_ok(c, 0) and _axle_ok(c, 2)
    lim_g = cfg[G_GYRO_LIMIT] + 0.1 * abs(rg) + 0.6 * max(0.0, acc - 0.4) + 0.1 * drdt
    was = (flags_prev & XF_GYRO) != 0
    gyro_bad = was
    if judged:
        bf = _judge(x, g + I_GF, rg - r_f, a, lim_g, was, True)
        br = _judge(x, g + I_GR, rg - r_r, a, lim_g, was, True)
        wheels_agree = not _judge(x, g + I_GFR, r_f - r_r, a, lim_g, False, True)
        same_way = x[g + I_GF] * x[g + I_GR] > 0.0
        gyro_bad = (bf and br and same_way and wheels_agree) if not was else (bf or br)
    if frozen_gyro(x, x[g + I_RAW], 0.5 * (r_f + r_r), judged):
        gyro_bad = True  # its reading froze while the wheels' yaw rate moved (``steps``)
    if c[C_GYRO_SCALE] > 0:
        gyro_bad = True  # found by ``_scale`` (a gyro scale error); for good (YAW_LOST too)
    r_ref = rg
    if gyro_bad:
        flags |= XF_GYRO | XF_YAW_LOST
        r_ref = 0.5 * (r_f + r_r)
        u[ob.YAW_RATE] = r_ref
        out |= 1 << OUT_GYRO
    # the yaw rate taken, its rate of change (the limits' transient allowance)
    _rate(x, g + I_R_PREV, g + I_DRDT, r_ref)
    # --- accelerometers against the kinematics (cleared only with evidence: a manoeuvre)
    # dv/dt of the wheels' median (one wheel's fault moves it little); a change faster than any
    # car's is a step of a wheel's measurement, not an acceleration: not taken (measured: a
    # wheel's 27 % step had ax blamed and replaced by the step's dv/dt). Of the wheels' own
    # speeds, not the slip-corrected ones: their slips come from ax, which this checks
    # (measured: ax ramped 3 m/s^2 off in 50 ms moved the corrected median's dv/dt +2 m/s^2)
    dv_raw = (v_med - x[g + I_V_PREV]) / DT
    x[g + I_V_PREV] = v_med
    if abs(dv_raw) <= DVDT_MAX:
        lowpass(x, g + I_DVDT, dv_raw, DT / DVDT_TAU)
    dvdt = x[g + I_DVDT]
    rv = r_ref * v
    ay_bad = (flags_prev & XF_AY) != 0
    ax_bad = (flags_prev & XF_AX) != 0
    # a calibrated vehicle knows the roll's gravity in ay (1 + g k_roll, where the IMU reads
    # it): the allowance for it goes, and the limit is ~2.5x tighter (ROLL_KNOWN_*)
    tilt = 1.0
    known = p[P_K_PRESENT] == 1.0
    if known:
        tilt = 1.0 + p[P_G] * p[P_K_SUSP + 2] * p[P_K_GRAV]
    # at the friction limit the kinematics these checks rest on do not hold (dVy/dt is large;
    # a spinning or locking wheel moves the wheels' dv/dt): judged only below LIMIT_HANDLING,
    # taken from the kinematics (a stuck ay cannot suspend its own check); flags held meanwhile
    limit_handling = max(abs(rv), abs(dvdt)) > LIMIT_HANDLING * p[P_G]
    if moving and not limit_handling:
        big = max(abs(rv), abs(u[ob.AY]))
        if known:
            lim_ay = ROLL_KNOWN_FLOOR + ROLL_KNOWN_REL * big + ROLL_KNOWN_DYN * abs(v) * drdt
        else:
            lim_ay = cfg[G_AY_LIMIT] + 0.3 * big + 0.3 * abs(v) * drdt
        steady_turn = abs(rv) > EVIDENCE_AY and drdt < EVIDENCE_DRDT
        if seed & SEED_AY:
            seed_residual(x, g + I_AYR, u[ob.AY] / tilt - rv)
        ay_bad = _judge(x, g + I_AYR, u[ob.AY] / tilt - rv, a, lim_ay, ay_bad, steady_turn)
        if known:  # an offset the transient limit lets through (``aysteady``)
            res_s = u[ob.AY] - rv * tilt - x[g + I_GYRO_OFS + 1]  # in ay's units
            ay_bad = ay_steady(x, g, res_s, rv, steady_turn, p[P_G]) or ay_bad
        lim_ax = cfg[G_AX_LIMIT] + 0.3 * min(abs(u[ob.AX]), abs(dvdt) + cfg[G_AX_LIMIT])
        if seed & SEED_AX:
            seed_residual(x, g + I_AXR, u[ob.AX] - dvdt)
        ax_bad = _judge(x, g + I_AXR, u[ob.AX] - dvdt, a, lim_ax, ax_bad, abs(dvdt) > EVIDENCE_AX)
        if x[g + I_AX_WHEELS] != 0.0:  # named by the wheels' consistency (``integrity``): out
            # until a speed change shows ax, less the offset learnt straight, on dv/dt
            ofs_ax = x[g + I_AXR] - x[g + I_GYRO_OFS + 2]
            if abs(dvdt) > EVIDENCE_AX and abs(ofs_ax) < AX_WHEELS_CLEAR:
                x[g + I_AX_WHEELS] = 0.0
            ax_bad = ax_bad or x[g + I_AX_WHEELS] != 0.0
        # the wheels slowing down while ax reads a push (or the other way round): ax is held
        # out (u's ax := dv/dt, the estimates DEGRADED) from the first cycle; lasting, it is
        # named (module docstring). The residual's low-pass took 0.13 s at a brake onset,
        # while the ekf's Fx followed the flipped ax by ~1000 N.
        ax_c = u[ob.AX] - x[g + I_GYRO_OFS + 2]  # less the ax offset (and grade) monitored
        opposite = (
            ax_c * dvdt < 0.0
            and min(abs(ax_c), abs(dvdt)) > AX_OPPOSITE_MIN
            and abs(ax_c - dvdt) > AX_OPPOSITE_DIFF
        )
        x[g + I_AX_OPPOSITE] = x[g + I_AX_OPPOSITE] + 1.0 if opposite else 0.0
        ax_bad = ax_bad or x[g + I_AX_OPPOSITE] >= AX_OPPOSITE_CYCLES
        if opposite and not ax_bad:
            u[ob.AX] = dvdt
            c[C_HELD] |= HELD_AX
    if ay_bad:
        flags |= XF_AY
        u[ob.AY] = rv * tilt  # what the accelerometer reads of r v (the modes remove gravity)
        x[g + I_AY_SUB] = u[ob.AY]
        out |= 1 << OUT_AY
    if ax_bad:
        flags |= XF_AX
        u[ob.AX] = max(-AX_SUBSTITUTE_MAX, min(AX_SUBSTITUTE_MAX, dvdt))
        x[g + I_AX_SUB] = u[ob.AX]
        out |= 1 << OUT_AX
    # --- the wheels' common scale (and the gyro's) from ay = r v in steady turns
    if speed_scale(u, x, p, c, cfg, rg, r_f, r_r, v, drdt, held, gyro_bad or ay_bad, moving):
        flags |= XF_SCALE
    # --- steering: its zero offset while straight, its sign and scale against the yaw rate
    wb = p[P_LF] + p[P_LR]
    d_kin = wb * r_ref / max(abs(v), 1.0)
    # straight and steady: a turn-in (the yaw rate lags the steering) is not an offset
    ddt = abs(_rate(x, g + I_D_PREV, g + I_DDT, u[ob.DELTA]))
    # (a turn-in is slow enough to pass as steady at 0.01 rad/s of road-wheel angle, and its
    # yaw rate lags: learnt as an offset, it cost 0.5-0.9 deg of yaw on the test set)
    steady = drdt < STEADY_DRDT and ddt < STEADY_DDELTA
    # the yaw rate less the gyro offset the straight-driving monitor sees (integrity's I_OFS):
    # a 0.5 deg/s offset would read as 1 mrad of steering at 20 m/s
    r_c = r_ref - (0.0 if gyro_bad else x[g + I_GYRO_OFS])
    d_straight = wb * r_c / max(abs(v), 1.0)
    straight = abs(r_c) < STRAIGHT_R and abs(u[ob.AY]) < STRAIGHT_AY and steady
    if moving and straight:
        if x[g + I_DOFS_T] == 0.0:
            x[g + I_DOFS] = u[ob.DELTA] - d_straight  # the first sample: no low-pass lag
        x[g + I_DOFS_T] += DT
        lowpass(x, g + I_DOFS, u[ob.DELTA] - d_straight, DT / STEER_OFS_TAU)
    limit_ofs = cfg[G_OFS_STEER] / p[P_STEER_RATIO]
    ofs = x[g + I_DOFS]
    if abs(ofs) > limit_ofs:
        flags |= XF_STEER_OFS
        ofs = limit_ofs if ofs > 0.0 else -limit_ofs
    if x[g + I_DOFS_T] < STEER_OFS_START:
        out |= 1 << OUT_STEER_UNKNOWN  # the ekf learns no offset before the steering's is known
    elif abs(ofs) > STEER_OFS_MIN:  # learnt: taken off
        u[ob.DELTA + 0] -= ofs
        u[ob.DELTA + 1] -= ofs
    steer_bad = (flags_prev & XF_STEER) != 0
    if moving:
        lim_d = cfg[G_STEER_LIMIT] + 0.5 * abs(d_kin) + 0.003 * abs(u[ob.AY]) + 0.03 * drdt
        if seed & SEED_STEER:
            seed_residual(x, g + I_DRES, u[ob.DELTA] - d_kin)
        steer_bad = _judge(
            x, g + I_DRES, u[ob.DELTA] - d_kin, a, lim_d, steer_bad,
            abs(r_ref) > TURN_R and drdt < EVIDENCE_DRDT,
        )  # fmt: skip
    if steer_bad:
        flags |= XF_STEER
        u[ob.DELTA + 0] = d_kin
        u[ob.DELTA + 1] = d_kin
    c[C_XFLAGS] = flags | (flags_prev & XF_AXLES)  # (judged and counted by ``integrity``)
    return out
