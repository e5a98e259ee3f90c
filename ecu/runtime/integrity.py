"""The ECU's integrity monitor, for every observer mode: spikes, inconsistent wheels, offsets.

Runs inside the compiled cycle (``ecu.runtime.cycle``), on the held inputs u of the cycle:
  ``check_wheels`` (before the observer step)
    frozen       a wheel's reading repeated exactly while the others' speed moved: named at
                 once (``frozenwheel``)
    spike        a wheel speed far from the observer's prediction is replaced by it, a few
                 samples at most (``wheelspike``)
    cross-checks the gyro, the accelerometers and the steering against what the wheels and
                 the kinematics imply (``crosscheck.check_sensors``, its docstring)
    axle step    both wheels of one axle stepped together in a cycle: both axles pending
                 until judged (``axlestep``)
    front/rear   the two axles' speeds at the CG agree up to the slips the expected shares of
                 M ax give; in mild driving (|ax| < MILD_AX, |ay| < MILD_AY, no wheel near
                 lifting), low-passed (G_FR_TAU), beyond G_FR_LIMIT the axle that moved away
                 from a speed reference (ax integrated, pulled to the wheels over G_FR_REF_TAU)
                 is taken out as a whole (C_AXLE_FLAG: both its wheels replaced by the other
                 axle's speed carried over by the kinematics); where the reference cannot tell
                 (neither deviates twice the other), XF_AXLES: no wheel is taken out and
                 every torque and Fx is sent INVALID (``quality``)
    consistency  the two wheels of an axle share their torque (one brake pressure, an open
                 differential), so they turn at the same speed up to the kinematics (yaw rate
                 times the track, from the gyro, or the wheels' own where the gyro is out) and
                 the slip difference their load difference gives (the axle's share of M ax,
                 over the slip stiffness times each wheel's quasi-static load, eq. 16):
                     d = [v_L / (1 + s_L) - v_R / (1 + s_R) + 2 E r cos(delta)] / v
                 low-passed twice: G_CONS_TAU in any driving, beyond G_CONS_LIMIT, and
                 G_CONS_MILD_TAU in mild driving only, beyond G_CONS_MILD (sensitive: the slip
                 model is good to ~0.2 % there). Either flags the wheel of the axle that is
                 further from the other axle's speed (both projected to the CG); it is taken
                 out (the ekf mode drops its measurement; the other modes get its partner's
                 speed carried over by the same kinematics) until evidence clears it: mild
                 driving with |d| below G_CONS_CLEAR and half of G_CONS_MILD. An axle that
                 agrees (below half of both limits) once the slips are taken with ax the
                 wheels' own dv/dt (plus the offset or grade the offset monitor learnt) is
                 not a wheel's fault but ax's: none is flagged, and after AX_EXPLAINS_TIME ax
                 is out (ACCEL_FAULT, ``crosscheck``'s ax stage keeps it). A 1.5 %
                 mis-scaled wheel is flagged within ~0.1 s of mild driving, a 3 % one within
                 ~0.15 s in any. The check holds (keeps its state) below G_CONS_VMIN, while
                 a wheel is near lifting (quasi-static load < LIFT_SHARE of its static load)
                 and while a wheel's share of M ax is at its tire's peak (``slips``: beyond
                 USE_MAX, until below PEAK_RELEASE: ABS, a locking wheel); through that hold
                 the residual is followed on, not judged, and pends (``peakhold``).
    swapped pair both axles' mild residuals of opposite signs: two wheels of one side
                 swapped, both axles pending (``wheelswap``)
    settling     an input newly taken out (or the steering found wrong) fed the estimates
                 until it was found: G_SETTLE_CYCLES of every estimate DEGRADED, and the ekf
                 mode opens its covariance (``ekf._open_after_take_out``); an input taken
                 back in starts the same period (it may still be off: the estimates follow
                 it until it is out again)
  ``check_offsets`` (after the observer step)
    While driving straight and steady (from the rear wheels' kinematic yaw rate and the
    steering angle, not the gyro), low-passed (G_OFS_TAU): gyro minus the wheels' yaw rate,
    ay minus yaw rate times speed, ax minus the derivative of the mean wheel speed. After
    G_OFS_MIN_TIME of straight driving, |offset| beyond G_OFS_GYRO / _AY / _AX is flagged
    (C_OFFSET_FLAGS). In the ekf mode its learnt offsets are checked against the same limits.
    The IMU values judged are the measured ones, before any cross-check's substitute.
The inputs taken out are told to the ekf mode in ``ekf_slots.A_OUT`` (bits 0..3 wheels, 4 gyro,
5 ax, 6 ay; 8..11 a wheel's spike replaced this cycle, which its gate counts as refused).
Float states in ``x[X_INTEG:]`` (``I_*``, ``integrity_slots``), flags and counts in the counters
c (``C_*``).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_slots import A_OUT, XAUX
from vecu.ecu.observer.params import P_EF, P_ER, P_RR
from vecu.ecu.runtime.axlestep import axle_step
from vecu.ecu.runtime.crosscheck import (
    N_XF,
    OUT_AX,
    OUT_AY,
    OUT_INPUTS,
    XF_AX,
    XF_AXLES,
    XF_AY,
    XF_STEER,
    check_sensors,
)
from vecu.ecu.runtime.frontrear import front_rear, ground_speed
from vecu.ecu.runtime.frozenwheel import frozen_wheels
from vecu.ecu.runtime.integrity_slots import (
    I_AS_AGE,
    I_AX_EXPLAINS,
    I_AX_SUB,
    I_AX_WHEELS,
    I_AY_SUB,
    I_CONS,
    I_CONS_ALT,
    I_CONS_M,
    I_CONS_M_ALT,
    I_DVDT,
    I_OFS,
    I_PRIMED,
    I_RAW,
    I_SLIPS,
    I_SLIPS_ALT,
    I_SS_AGE,
    I_STRAIGHT_T,
    I_V_PREV,
    I_VREF_SET,
    I_X_PRIMED,
)
from vecu.ecu.runtime.peakhold import at_peak, follow
from vecu.ecu.runtime.peakhold import close as close_hold
from vecu.ecu.runtime.pending import MILD_PENDING, PEND_AXLE, mark
from vecu.ecu.runtime.pending import clear as clear_pending
from vecu.ecu.runtime.residual import DT, lowpass, mean_wheel_speed
from vecu.ecu.runtime.slips import expected_slips
from vecu.ecu.runtime.slots import (
    C_AXLE_FLAG,
    C_CYCLES,
    C_INCONSISTENT,
    C_INCONSISTENT_CYCLES,
    C_OFFSET_CYCLES,
    C_OFFSET_FLAGS,
    C_SETTLE_UNTIL,
    C_XFLAG_CYCLES,
    C_XFLAGS,
    C_XFLAGS_PREV,
    G_CONS_CLEAR,
    G_CONS_LIMIT,
    G_CONS_MILD,
    G_CONS_MILD_TAU,
    G_CONS_TAU,
    G_CONS_VMIN,
    G_OFS_AX,
    G_OFS_AY,
    G_OFS_GYRO,
    G_OFS_MIN_TIME,
    G_OFS_TAU,
    G_SETTLE_CYCLES,
)
from vecu.ecu.runtime.wheelspike import wheel_spikes
from vecu.ecu.runtime.wheelswap import swapped_pair

OFS_GYRO, OFS_AY, OFS_AX = 1, 2, 4  # bits of C_OFFSET_FLAGS
STRAIGHT_DELTA = 0.01  # [rad] road-wheel angle below which the car can be going straight
STRAIGHT_YAW = 0.02  # [rad/s] |wheels' yaw rate| below which it is
STEADY_AX = 1.5  # [m/s^2] |ax| below which wheel slip changes little
LIFT_SHARE = 0.35  # [-] a wheel load below this share of its static load: consistency held
# mild driving, where the slip model is good to ~0.2 % (measured: left/right 0.19 %, front/rear
# 0.39 % low-passed, on the shipped scenarios x vehicles 1 and 2): the sensitive stages judge
SETTLE_FLAGS = XF_STEER | XF_AXLES  # flags that start a settling period without an input out
AX_EXPLAINS_TIME = 0.2  # [s] an axle's disagreement that only ax explains, this long: ax out
AX_ALT_SAME = 0.02  # [m/s^2] the two ax closer: one set of slips (0.02 m/s^2 of ax moves a
# wheel's slip by ~1e-4, both of an axle alike: their difference well under the mild 4.5e-3)
MILD_AX = 2.0  # [m/s^2]
MILD_AY = 5.0  # [m/s^2]


@kernel
def reprime(x) -> None:
    """After cycles without the observer (an outage): the monitors' previous-cycle states
    (speeds, rates, the speed reference) start again from the next cycle's inputs."""
    g = ob.X_INTEG
    x[g + I_PRIMED] = 0.0
    x[g + I_VREF_SET] = 0.0
    x[g + I_X_PRIMED] = 0.0
    x[g + I_SS_AGE] = 0.0  # the wheels' steps: the catch-up after an outage is none
    x[g + I_AS_AGE] = 0.0
    x[g + I_AS_AGE + 1] = 0.0


@kernel
def check_wheels(u, x, p, c, cfg) -> None:
    """Spikes, the sensors' cross-checks (``crosscheck``), the axles' front/rear and
    left/right consistency (module docstring); replaces bad samples in u and tells the ekf
    mode which inputs are out of its filter (``ekf_slots.A_OUT``)."""
    g = ob.X_INTEG
    clear_pending(c)  # the checks below set what is on its way this cycle (``pending``)
    frozen = frozen_wheels(u, x, p, c)  # on the readings as decoded (``frozenwheel``)
    spiked = wheel_spikes(u, x, c, cfg)  # (``wheelspike``)
    slips = x[g + I_SLIPS : g + I_SLIPS + 4]
    # an accelerometer out since an earlier cycle: its substitutes give the slips, which the
    # gyro's vote reads (measured: ay's sign flipped mirrored the loads in a braking turn, the
    # wheels' yaw rate read 0.45 against the gyro's 0.21 rad/s and the gyro was named)
    ay_raw, ax_raw = u[ob.AY], u[ob.AX]
    if c[C_XFLAGS] & XF_AY:
        u[ob.AY] = x[g + I_AY_SUB]
    if c[C_XFLAGS] & XF_AX:
        u[ob.AX] = x[g + I_AX_SUB]
    least, use = expected_slips(u, p, slips)
    u[ob.AY], u[ob.AX] = ay_raw, ax_raw
    v = mean_wheel_speed(u, p)
    # held at low speed, and near a wheel lift: an almost unloaded wheel slips as it likes
    # (measured: the inner wheels at 9 m/s^2, sine with dwell, disagreed by 2-3 %), and near
    # a tire's peak (``peakhold``)
    peak = at_peak(x, use)
    lifting = abs(v) < cfg[G_CONS_VMIN] or least < LIFT_SHARE
    held = lifting or peak
    out = check_sensors(u, x, p, c, cfg, slips, held) | spiked
    if out & ((1 << OUT_AX) | (1 << OUT_AY)):
        # an accelerometer out: the slips its shares of M ax and the loads gave were wrong too
        # (measured: ay's sign flipped mirrored the loads, and the left/right check blamed FL)
        least, use = expected_slips(u, p, slips)
        peak = at_peak(x, use)
        lifting = abs(v) < cfg[G_CONS_VMIN] or least < LIFT_SHARE
        held = lifting or peak
    mild = not held and abs(u[ob.AX]) < MILD_AX and abs(u[ob.AY]) < MILD_AY
    # the second hypothesis: the slips with ax the wheels' own dv/dt plus the offset (or grade)
    # the straight-driving monitor learnt. An axle that disagrees with the IMU's ax in the
    # slips and agrees with this one is no wheel's fault: ax is (measured: ax 1 m/s^2 off in a
    # turn, the inner rear wheel's expected slip 0.75 % off its partner's; RL was blamed)
    slips_alt = x[g + I_SLIPS_ALT : g + I_SLIPS_ALT + 4]
    ax_taken = u[ob.AX]
    ax_alt = x[g + I_DVDT] + x[g + I_OFS + 2]
    if abs(ax_alt - ax_taken) < AX_ALT_SAME:  # the same slips (most cycles): not recomputed
        for k in range(4):
            slips_alt[k] = slips[k]
    else:
        u[ob.AX] = ax_alt
        expected_slips(u, p, slips_alt)
        u[ob.AX] = ax_taken
    ax_explains = False
    axle_step(u, x, p, c, cfg, not lifting, v)  # a step of one axle (``axlestep``)
    xflags = front_rear(u, x, p, c, cfg, slips, v, mild)
    r = u[ob.YAW_RATE]
    a = DT / cfg[G_CONS_TAU]
    am = DT / cfg[G_CONS_MILD_TAU]
    for axle in range(2):
        kl = 2 * axle
        kr = kl + 1
        if c[C_AXLE_FLAG + axle] > 0:
            out |= 3 << kl
            continue
        e = p[P_EF] if axle == 0 else p[P_ER]
        cd = math.cos(u[ob.DELTA + kl])
        vl = ground_speed(u, p, slips, kl)
        vr = ground_speed(u, p, slips, kr)
        flagged = c[C_INCONSISTENT + kl] + c[C_INCONSISTENT + kr] > 0
        if not held:
            d = (vl - vr + 2.0 * e * r * cd) / v
            lowpass(x, g + I_CONS + axle, d, a)
            va = ground_speed(u, p, slips_alt, kl) - ground_speed(u, p, slips_alt, kr)
            d_alt = (va + 2.0 * e * r * cd) / v
            lowpass(x, g + I_CONS_ALT + axle, d_alt, a)
            if mild:
                lowpass(x, g + I_CONS_M + axle, d, am)
                lowpass(x, g + I_CONS_M_ALT + axle, d_alt, am)
        elif not lifting:  # near the peak: followed on, never judged (``peakhold``)
            follow(x, c, cfg, axle, (vl - vr + 2.0 * e * r * cd) / v, a, flagged)
        dl = x[g + I_CONS + axle]
        dm = x[g + I_CONS_M + axle]
        # fast (G_CONS_LIMIT) in any driving, sensitive (G_CONS_MILD) in mild driving; a flag
        # clears only on evidence: below both clear levels, in mild driving
        bad = abs(dl) > cfg[G_CONS_LIMIT] or abs(dm) > cfg[G_CONS_MILD]
        if flagged:
            bad = abs(dl) > cfg[G_CONS_CLEAR] or abs(dm) > 0.5 * cfg[G_CONS_MILD] or not mild
        stuck = (frozen >> kl) & 3
        if stuck and not flagged:
            c[C_INCONSISTENT + (kl if stuck & 1 else kr)] = 1  # named, not voted
            flagged = bad = True
        elif stuck:
            bad = True
        if bad and not flagged:
            # both axles off the gyro the same way, by about as much: the gyro's fault, not a
            # wheel's (``crosscheck`` judges it); one axle off alone is a wheel
            o = 1 - axle
            mine = dm if abs(dm) > cfg[G_CONS_MILD] else dl
            theirs = x[g + I_CONS_M + o] if abs(dm) > cfg[G_CONS_MILD] else x[g + I_CONS + o]
            eo = p[P_EF] if o == 0 else p[P_ER]
            mine_r = mine / (2.0 * e * cd)  # [rad/s per m/s of speed]: yaw-rate units
            theirs_r = theirs / (2.0 * eo * math.cos(u[ob.DELTA + 2 * o]))
            if mine_r * theirs_r > 0.0 and abs(theirs_r) > 0.5 * abs(mine_r):
                bad = False
            elif (
                abs(x[g + I_CONS_ALT + axle]) < 0.5 * cfg[G_CONS_LIMIT]
                and abs(x[g + I_CONS_M_ALT + axle]) < 0.5 * cfg[G_CONS_MILD]
            ):
                bad = False  # the second hypothesis explains it: ax, not a wheel
                ax_explains = True
        if not bad and not flagged and not held:
            near = max(abs(dl) / cfg[G_CONS_LIMIT], MILD_PENDING * abs(dm) / cfg[G_CONS_MILD])
            mark(c, PEND_AXLE << axle, near)  # on its way (``pending``)
        if bad:
            if not flagged:
                # the wheel further from the other axle's speed (both at the CG) is the bad one
                o = 2 - kl
                ev = p[P_EF] if o == 0 else p[P_ER]
                vo = 0.0
                for j in (o, o + 1):
                    side = 1.0 if j % 2 == 0 else -1.0
                    vj = ground_speed(u, p, slips, j)
                    vo += 0.5 * (vj + side * ev * r * math.cos(u[ob.DELTA + j]))
                dev_l = abs(vl + e * r * cd - vo)
                dev_r = abs(vr - e * r * cd - vo)
                c[C_INCONSISTENT + (kl if dev_l > dev_r else kr)] = 1
            bad_k = kl if c[C_INCONSISTENT + kl] > 0 else kr
            good = kr if bad_k == kl else kl
            c[C_INCONSISTENT_CYCLES + bad_k] += 1
            out |= 1 << bad_k
            # substitute: the partner's speed carried over the track (ISO: left = -E r)
            vg = vr if good == kr else vl
            vb = vg - 2.0 * e * r * cd if bad_k == kl else vg + 2.0 * e * r * cd
            u[ob.OMEGA + bad_k] = vb * (1.0 + slips[bad_k]) / p[P_RR + bad_k]
        else:
            c[C_INCONSISTENT + kl] = 0
            c[C_INCONSISTENT + kr] = 0
    swapped_pair(x, c, g)  # two wheels of one side swapped: both axles pending (``wheelswap``)
    close_hold(x, c, cfg, peak)
    flags = (c[C_XFLAGS] & ~XF_AXLES) | xflags
    x[g + I_AX_EXPLAINS] = x[g + I_AX_EXPLAINS] + DT if ax_explains else 0.0
    if x[g + I_AX_EXPLAINS] >= AX_EXPLAINS_TIME:
        flags |= XF_AX  # out from the next cycle, until crosscheck's evidence clears it
        x[g + I_AX_WHEELS] = 1.0
    # a new input out (or the steering): the estimates it fed until it was found are settling;
    # an input taken back in too (measured: a rear axle 3 % off, cleared in a sine with dwell
    # while still off, sent Vx 0.26 m/s and RL's torque 380 N m off VALID before it was out
    # again as FRONT_REAR)
    was_out = int(x[XAUX + A_OUT])
    if ((out ^ was_out) & OUT_INPUTS) != 0 or (flags & ~c[C_XFLAGS_PREV] & SETTLE_FLAGS) != 0:
        c[C_SETTLE_UNTIL] = c[C_CYCLES] + np.int64(cfg[G_SETTLE_CYCLES])
    c[C_XFLAGS_PREV] = flags
    c[C_XFLAGS] = flags
    for i in range(N_XF):
        if (flags >> i) & 1:
            c[C_XFLAG_CYCLES + i] += 1
    x[XAUX + A_OUT] = float(out)


@kernel
def check_offsets(u, x, p, y, c, cfg, mode: int) -> None:
    """Offsets beyond their plausible range (module docstring) into C_OFFSET_FLAGS."""
    g = ob.X_INTEG
    v = mean_wheel_speed(u, p)
    if x[g + I_PRIMED] == 0.0:
        x[g + I_V_PREV] = v
        x[g + I_PRIMED] = 1.0
    dvdt = (v - x[g + I_V_PREV]) / DT
    x[g + I_V_PREV] = v
    # judged on the measurements before any cross-check's substitute (crosscheck's I_RAW)
    rg, ay, ax = u[ob.YAW_RATE], u[ob.AY], u[ob.AX]
    if x[g + I_X_PRIMED] != 0.0:
        rg, ay, ax = x[g + I_RAW], x[g + I_RAW + 1], x[g + I_RAW + 2]
    r_w = (u[ob.OMEGA + 3] * p[P_RR + 3] - u[ob.OMEGA + 2] * p[P_RR + 2]) / (2.0 * p[P_ER])
    straight = (
        abs(u[ob.DELTA]) < STRAIGHT_DELTA
        and abs(r_w) < STRAIGHT_YAW
        and abs(ax) < STEADY_AX
        and abs(v) > cfg[G_CONS_VMIN]
    )
    if straight:
        a = DT / cfg[G_OFS_TAU]
        x[g + I_STRAIGHT_T] += DT
        lowpass(x, g + I_OFS, rg - r_w, a)
        lowpass(x, g + I_OFS + 1, ay - r_w * v, a)
        lowpass(x, g + I_OFS + 2, ax - dvdt, a)
    flags = 0
    limits = (cfg[G_OFS_GYRO], cfg[G_OFS_AY], cfg[G_OFS_AX])
    if x[g + I_STRAIGHT_T] >= cfg[G_OFS_MIN_TIME]:
        for i in range(3):
            if abs(x[g + I_OFS + i]) > limits[i]:
                flags |= 1 << i
    if mode == ob.MODE_EKF and y[ob.OFS_LEARNT] > 0.5:
        learnt = (y[ob.OFS_YAW_RATE], y[ob.OFS_AY], y[ob.OFS_AX])
        for i in range(3):
            if abs(learnt[i]) > limits[i]:
                flags |= 1 << i
    c[C_OFFSET_FLAGS] = flags
    for i in range(3):
        if (flags >> i) & 1:
            c[C_OFFSET_CYCLES + i] += 1


@kernel
def monitored_offsets(x, y, mode: int):
    """(gyro, ay, ax) offsets to report: the ekf mode's learnt ones, else the monitor's."""
    g = ob.X_INTEG
    if mode == ob.MODE_EKF and y[ob.OFS_LEARNT] > 0.5:
        return y[ob.OFS_YAW_RATE], y[ob.OFS_AY], y[ob.OFS_AX]
    return x[g + I_OFS], x[g + I_OFS + 1], x[g + I_OFS + 2]
