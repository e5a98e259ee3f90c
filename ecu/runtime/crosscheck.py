"""Analytical redundancy between the sensors: when two disagree, which one is wrong.

Runs inside the compiled cycle, in ``integrity.check_wheels`` between the wheel-spike stage
and the axles' left/right consistency, on the held inputs u of the cycle (every mode). Each
sensor is compared with what the others imply, low-passed over G_X_TAU:
    wheel yaw rates   r_f = (v_FR - v_FL) / (2 E_F cos d),  r_r = (v_RR - v_RL) / (2 E_R),
                      v_k = w_k R_k / (1 + s_k) with the expected slips s_k of the axles'
                      shares of M ax (``slips.expected_slips``)
    steps             ay, ax and the steering: a change no car makes in a cycle is held, then
                      its residual below judged at once; a smaller step of the gyro, of
                      ay - r v or of ax keeps its check pending until explained (``steps``)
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
                      beyond G_AX_LIMIT + 0.3 |ax| (the limit low-passed like the residual):
                      ax is out (u's ax := dv/dt), flagged ACCEL_FAULT; ax and dv/dt of
                      opposite signs (AX_OPPOSITE_*): held out at once, named if it lasts;
                      named by the wheels' consistency too (``integrity``: an axle that only
                      ax makes disagree), then out until a speed change shows it within
                      AX_WHEELS_CLEAR of dv/dt (``axcheck``)
                      (ay and ax are judged only below LIMIT_HANDLING of |r v| and |dv/dt|:
                      at the friction limit the kinematics do not hold)
    mounting yaw      ax and ay against dv/dt - r Vy and r v: a turned IMU (``imuyaw``),
                      both pending (DEGRADED, no flag) while its fit is beyond 3 deg
    steering          d - L r / v beyond its limit in a turn (a flipped sign, a gross
                      scale), its zero offset learnt while straight (``steering``): out (u's
                      angles := L r / v), flagged STEER_FAULT; until the offset is known the
                      ekf mode learns no offset.
    speed scale       every wheel off by one scale, or the gyro's scale, from ay = r v in
                      steady turns (``speedscale.speed_scale``): Vx INVALID, or the gyro out
Each residual is judged twice (``residual.judge``): low-passed over G_X_TAU against its limit,
and over FAST_TAU against FAST_FACTOR times it (a gross fault is out within a cycle or two). The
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
modes run on the substitutes. Float states in ``x[X_INTEG + I_*]`` (``integrity_slots``),
flags in C_XFLAGS.
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_K_PRESENT, P_KS_ROLL_GRAD
from vecu.ecu.observer.params import P_EF, P_ER, P_G, P_RR
from vecu.ecu.runtime.axcheck import check_ax
from vecu.ecu.runtime.aysteady import ay_steady
from vecu.ecu.runtime.gyrovote import VOTE_FLOOR, VOTE_REL, outvoted
from vecu.ecu.runtime.imuyaw import mounting_yaw
from vecu.ecu.runtime.integrity_slots import (
    I_AX_SUB,
    I_AXR,
    I_AY_SUB,
    I_AYR,
    I_D_PREV,
    I_DDT,
    I_DRDT,
    I_DVDT,
    I_GF,
    I_GFR,
    I_GR,
    I_GYRO_OFS,
    I_R_LAST,
    I_R_PREV,
    I_RAW,
    I_X_PRIMED,
    I_X_V_PREV,
)
from vecu.ecu.runtime.pending import PEND_AX, PEND_AY, PEND_GYRO, PEND_STEER, mark
from vecu.ecu.runtime.residual import DT, judge, rate, share
from vecu.ecu.runtime.slots import (
    C_CYCLES,
    C_GYRO_SCALE,
    C_GYRO_SPIKE_RUN,
    C_GYRO_SPIKE_UNTIL,
    C_GYRO_SPIKES,
    C_HELD,
    C_INCONSISTENT,
    C_XFLAGS,
    G_AY_LIMIT,
    G_CONS_VMIN,
    G_GYRO_JUMP,
    G_GYRO_LIMIT,
    G_SPIKE_FLAG,
    G_SPIKE_MAX,
    G_X_TAU,
)
from vecu.ecu.runtime.speedscale import XF_SCALE, lowpass, scale_step, speed_scale
from vecu.ecu.runtime.steering import (
    EVIDENCE_DRDT,
    check_steering,
)
from vecu.ecu.runtime.steps import (
    HELD_AY,
    SEED_AY,
    ay_residual_step,
    frozen_gyro,
    gyro_step,
    hold_steps,
    idle_step,
    prime_steps,
    seed_residual,
    step_pending,
    step_seen,
)
from vecu.ecu.runtime.validate import median4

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

# ay against r v on a calibrated vehicle (the roll's gravity removed): measured fault-free, the
# slow residual 0.59 and the fast 0.35 of this limit (sine with dwell, vehicle 1, at the worst);
# a flipped ay at 1 m/s^2 is out within a few cycles (with the uncalibrated limit: never)
ROLL_KNOWN_FLOOR = 0.6  # [m/s^2]
ROLL_KNOWN_REL = 0.15  # [-]
ROLL_KNOWN_DYN = 0.4  # [s]: of v |dr/dt| (dVy/dt in a transient)
AX_SUBSTITUTE_MAX = 15.0  # [m/s^2] the substitute for ax stays a car's
EVIDENCE_AY = 1.5  # [m/s^2] |r v| that shows an ay flag was wrong (or right): a turn
# (a transient's allowance in the limits must not clear one: a flipped ay cleared at a brake)
LIMIT_HANDLING = 0.8  # [g] |r v| or |dv/dt| beyond: the accelerometers' checks hold (measured:
# sine with dwell, vehicle 2, Monte Carlo cars: at |r v| 0.9 g the inside front wheel spun up
# 11 % in 0.1 s, the wheels' dv/dt read +4.7 m/s^2 and ax, then ay, were flagged on 6 of 24 runs)
DVDT_MAX = 12.0  # [m/s^2] a per-cycle change of the median speed beyond: a step, not taken
DVDT_TAU = 0.1  # [s] low-pass of dv/dt (the ax substitute: ABS ripple differentiated)


@kernel
def _take_gyro_out(u, r_f: float, r_r: float, flags: int, out: int) -> tuple[float, int, int]:
    """The gyro out: u's yaw rate := the wheels' (r_f + r_r) / 2, returned as the yaw rate
    taken, with ``flags`` | XF_GYRO | XF_YAW_LOST and ``out`` | the ekf's OUT_GYRO bit."""
    r_w = 0.5 * (r_f + r_r)
    u[ob.YAW_RATE] = r_w
    return r_w, flags | XF_GYRO | XF_YAW_LOST, out | 1 << OUT_GYRO


@kernel
def _axle_ok(c, kl: int) -> bool:
    return c[C_INCONSISTENT + kl] == 0 and c[C_INCONSISTENT + kl + 1] == 0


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
    first = x[g + I_X_PRIMED] == 0.0
    if first:
        x[g + I_R_LAST] = u[ob.YAW_RATE]
        x[g + I_R_PREV] = u[ob.YAW_RATE]
        x[g + I_D_PREV] = u[ob.DELTA]
        x[g + I_DRDT] = 0.0
        x[g + I_DDT] = 0.0
        x[g + I_X_V_PREV] = v_med
        x[g + I_DVDT] = u[ob.AX]
        prime_steps(u, x)
        x[g + I_X_PRIMED] = 1.0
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
    gyro_step(x, c, rg, not first and not flags_prev & XF_GYRO)  # pending until explained
    if cyc < c[C_GYRO_SPIKE_UNTIL]:
        flags |= XF_GYRO_SPIKE
    # --- gyro against the two axles' wheel yaw rates (both must agree with each other)
    acc = math.sqrt(u[ob.AX] * u[ob.AX] + u[ob.AY] * u[ob.AY]) / p[P_G]
    drdt = abs(x[g + I_DRDT])
    axles_ok = moving and _axle_ok(c, 0) and _axle_ok(c, 2)
    judged = axles_ok and not held
    lim_g = cfg[G_GYRO_LIMIT] + 0.1 * abs(rg) + 0.6 * max(0.0, acc - 0.4) + 0.1 * drdt
    was = (flags_prev & XF_GYRO) != 0
    gyro_bad = was
    if judged:
        # a gyro that was out is cleared only in mild driving, where lim_g has no allowance
        # for the slips (measured: a 5 deg/s offset cleared at a brake onset in a turn, where
        # half of lim_g grew beyond it, and its yaw rate went out VALID 0.09 rad/s off)
        mild = acc <= 0.4 and drdt < EVIDENCE_DRDT
        step_seen(x, 2, g + I_GR, mild, x[g + I_GYRO_OFS])
        bf = judge(x, g + I_GF, rg - r_f, a, lim_g, was, mild)
        br = judge(x, g + I_GR, rg - r_r, a, lim_g, was, mild)
        wheels_agree = not judge(x, g + I_GFR, r_f - r_r, a, lim_g, False, True)
        same_way = x[g + I_GF] * x[g + I_GR] > 0.0
        gyro_bad = (bf and br and same_way and wheels_agree) if not was else (bf or br)
        if not gyro_bad and same_way and wheels_agree:  # both axles on the way (``pending``)
            mark(c, PEND_GYRO, min(share(x, g + I_GF, lim_g), share(x, g + I_GR, lim_g)))
        ay_witness = not flags_prev & XF_AY and not c[C_HELD] & HELD_AY  # (ay out: no vote)
        steady = drdt < EVIDENCE_DRDT and v > 5.0
        if not gyro_bad and wheels_agree and same_way and steady and ay_witness:
            # outvoted: ay (last cycle's residual) agrees with the wheels, both against it
            lim_v = VOTE_FLOOR + VOTE_REL * abs(r_f + r_r) * 0.5
            gyro_bad = outvoted(x, g, v, lim_v)
        step_pending(x, c, 2, g + I_GR, gyro_bad, True, mild, PEND_GYRO)
    else:
        idle_step(x, c, 2, g + I_GR, moving, PEND_GYRO)
    if frozen_gyro(x, x[g + I_RAW], 0.5 * (r_f + r_r), judged, axles_ok and held):
        gyro_bad = True  # its reading froze while the wheels' yaw rate moved (``steps``)
    if c[C_GYRO_SCALE] > 0:
        gyro_bad = True  # found by ``_scale`` (a gyro scale error); for good (YAW_LOST too)
    r_ref = rg
    if gyro_bad:
        r_ref, flags, out = _take_gyro_out(u, r_f, r_r, flags, out)
    # the yaw rate taken, its rate of change (the limits' transient allowance)
    rate(x, g + I_R_PREV, g + I_DRDT, r_ref)
    # --- accelerometers against the kinematics (cleared only with evidence: a manoeuvre)
    # dv/dt of the wheels' median (one wheel's fault moves it little); a change faster than any
    # car's is a step of a wheel's measurement, not an acceleration: not taken (measured: a
    # wheel's 27 % step had ax blamed and replaced by the step's dv/dt). Of the wheels' own
    # speeds, not the slip-corrected ones: their slips come from ax, which this checks
    # (measured: ax ramped 3 m/s^2 off in 50 ms moved the corrected median's dv/dt +2 m/s^2)
    dv_raw = (v_med - x[g + I_X_V_PREV]) / DT
    x[g + I_X_V_PREV] = v_med
    if abs(dv_raw) <= DVDT_MAX:
        lowpass(x, g + I_DVDT, dv_raw, DT / DVDT_TAU)
    dvdt = x[g + I_DVDT]
    rv = r_ref * v
    ay_bad = (flags_prev & XF_AY) != 0
    ax_bad = (flags_prev & XF_AX) != 0
    # the IMU's mounting yaw (``imuyaw``; near a wheel's lift too: the fit is no worse there)
    mounting_yaw(u, x, c, g, v, r_ref, dvdt, not (gyro_bad or ay_bad or ax_bad or c[C_HELD]))
    # a calibrated vehicle knows the roll's gravity in ay (1 + g k_roll, where the IMU reads
    # it): the allowance for it goes, and the limit is ~2.5x tighter (ROLL_KNOWN_*)
    tilt = 1.0
    known = p[P_K_PRESENT] == 1.0
    if known:
        tilt = 1.0 + p[P_G] * p[P_KS_ROLL_GRAD] * p[P_K_GRAV]
    res_ay = u[ob.AY] / tilt - rv  # ay's residual against the yaw rate taken
    ay_residual_step(x, c, res_ay, not first, gyro_bad or was)  # its steps (``steps``)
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
        quiet = drdt < EVIDENCE_DRDT  # (ay's residual is dVy/dt in a transient: ``steps``)
        step_seen(x, 0, g + I_AYR, quiet, x[g + I_GYRO_OFS + 1])  # pending until explained
        if seed & SEED_AY or (gyro_bad and not was):
            # (a gyro out since this cycle: ay's residual restarts from the wheels' yaw rate)
            seed_residual(x, g + I_AYR, res_ay)
        ay_bad = judge(x, g + I_AYR, res_ay, a, lim_ay, ay_bad, steady_turn)
        if not ay_bad:
            mark(c, PEND_AY, share(x, g + I_AYR, lim_ay))
        step_pending(x, c, 0, g + I_AYR, ay_bad, True, quiet, PEND_AY)
        newly_ay = ay_bad and not flags_prev & XF_AY
        # ay found off against the gyro: the wheels' yaw rate is the third vote
        voted = newly_ay and judged and not gyro_bad and v > 1.0
        if voted and outvoted(x, g, v, cfg[G_GYRO_LIMIT]):
            gyro_bad = True  # the gyro it is: ay agrees with the wheels
            r_ref, flags, out = _take_gyro_out(u, r_f, r_r, flags, out)
            rv = r_ref * v
            seed_residual(x, g + I_AYR, u[ob.AY] / tilt - rv)
            ay_bad = False
        if known:  # an offset the transient limit lets through (``aysteady``)
            res_s = u[ob.AY] - rv * tilt - x[g + I_GYRO_OFS + 1]  # in ay's units
            ay_bad = ay_steady(x, g, res_s, rv, steady_turn, p[P_G]) or ay_bad
        ax_bad = check_ax(u, x, c, cfg, g, a, seed, dvdt, ax_bad)  # (``axcheck``)
    else:  # not judged: a step stays pending at the limit, goes when the car stops
        idle_step(x, c, 0, g + I_AYR, moving, PEND_AY)
        idle_step(x, c, 1, g + I_AXR, moving, PEND_AX)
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
    scale_step(u, x, p, c, cfg, moving)  # a step of it: pending until judged in turns
    # --- steering: its zero offset while straight, its sign and scale against the yaw rate
    beyond, unknown, steer_bad, near = check_steering(
        u, x, p, cfg, g, a, seed, r_ref, v, drdt, gyro_bad, moving, (flags_prev & XF_STEER) != 0
    )
    mark(c, PEND_STEER, near)  # on its way (``pending``; a step of it too: ``steering``)
    if beyond:
        flags |= XF_STEER_OFS
    if unknown:
        out |= 1 << OUT_STEER_UNKNOWN  # the ekf learns no offset before the steering's is known
    if steer_bad:
        flags |= XF_STEER
    c[C_XFLAGS] = flags | (flags_prev & XF_AXLES)  # (judged and counted by ``integrity``)
    return out
