"""A quality for every estimate of the cycle (EST_QUALITY) and the sensor diagnostics (ECU_DIAG).

Codes: Q_VALID 0 (within the stated accuracy), Q_DEGRADED 1 (usable, accuracy reduced),
Q_INVALID 2 (the value is also sent as its invalid raw). ``apply_quality`` runs after
``publish.publish`` has written the values; an estimate already NaN is INVALID, the others
start VALID and are lowered by these rules (the worst wins):
    observer not converged (y[CONVERGED] == 0)     every estimate but Fz        DEGRADED
    wheel k flagged SPIKE (integrity, last 1 s)      T_k, FX_k                    DEGRADED
    wheel k flagged INCONSISTENT                     T_k, FX_k, FY_k              INVALID
                                                     VX, VY, SIDESLIP,            DEGRADED
                                                     the other FX_*, T_*
    gyro offset beyond its range                     YAW_RATE, YAW_ANGLE          INVALID
                                                     VY, SIDESLIP, FY_*           DEGRADED
    ay offset beyond its range                       VY, SIDESLIP, FY_*, FZ_*     DEGRADED
    ax offset beyond its range                       VX, FX_*, T_*, FZ_*          DEGRADED
    wheel k near the friction peak (Q_PAST_PEAK)     T_k, FX_k, FY_k              DEGRADED
    ekf mode: a standard deviation above its class (SD_LIMITS)                   DEGRADED
  the sensors' cross-checks (``crosscheck``; the wheels' axle flag counts as INCONSISTENT):
    gyro spike (last 1 s)                            YAW_RATE                     DEGRADED
    gyro inconsistent (out of the filter)            YAW_RATE, YAW_ANGLE          INVALID
                                                     VY, SIDESLIP, FY_*           DEGRADED
    yaw lost (the gyro was out earlier)              YAW_ANGLE                    INVALID
    ay inconsistent (out)                            VY, SIDESLIP, FY_*, FZ_*,    DEGRADED
                                                     FX_*, T_*
    ax inconsistent (out)                            VX, FX_*, T_*, FZ_*          DEGRADED
    steering inconsistent (sign, scale)              VY, SIDESLIP, FY_*           INVALID
                                                     FX_*, T_*                    DEGRADED
                                  (paper, extended)  YAW_RATE, YAW_ANGLE          DEGRADED
    steering offset beyond its range                 VY, SIDESLIP, FY_*           DEGRADED
    a step of ay held (``steps``, this cycle)        VY, SIDESLIP, FY_*, FZ_*     DEGRADED
    a step of ax held                                VX, FX_*, T_*, FZ_*          DEGRADED
    a step of the steering held                      VY, SIDESLIP, FY_*           DEGRADED
    a check on its way to a verdict (``pending``):
      the gyro's                                     YAW_RATE, YAW_ANGLE, VY,     DEGRADED
                                                     SIDESLIP, FY_* (ekf: VX too)
      ay's                                           VY, SIDESLIP, FY_*, FZ_*     DEGRADED
      ax's                                           VX, FX_*, T_*, FZ_*          DEGRADED
      an axle's left/right                           VX, every FX_*, T_*          DEGRADED
      both axles (a step of one, a swap)             and VY, SIDESLIP             DEGRADED
      the wheels' common scale (a step of it)        VX, VY, SIDESLIP             DEGRADED
                                  (paper, extended)  YAW_RATE, YAW_ANGLE, FY_*,   DEGRADED
                                                     FX_*, T_*
    an axle out (both its wheels INCONSISTENT)       VX, every FX_*, T_*          DEGRADED
    front/rear axles disagree, which unknown         VX, FX_*, T_*                INVALID
                                                     VY, SIDESLIP                 DEGRADED
    every wheel off by one scale (speed scale)       VX                           INVALID
                                                     VY, SIDESLIP                 DEGRADED
    ay = r v off in steady turns, unnamed (a tire,   VX, YAW_ANGLE                DEGRADED
    the gyro or the calibration: speedscale;
    EST_QUALITY.SCALE_UNSURE)
    settling (G_SETTLE_CYCLES after an input was     every estimate but FZ        DEGRADED
    taken out, or the steering found wrong)
  the laws the estimates obey (``consistency``; EST_QUALITY.SUM_F*_FAULT):
    sum Fx off M ax (RMS over 1 s beyond 0.08 g)     FX_*, T_*                    DEGRADED
    sum Fy off M ay                                  FY_*, VY, SIDESLIP           DEGRADED
    sum Fz off M g (beyond 5 %)                      FZ_*                         DEGRADED
The worst code of the cycle is counted (C_QUALITY_CYCLES), so a run's summary says how much
of it was VALID, DEGRADED and INVALID: a mis-scaled wheel cannot make a run "valid 99.8 %".
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.consistency import SUM_FX, SUM_FY, SUM_FZ
from vecu.ecu.runtime.crosscheck import (
    XF_AX,
    XF_AXLES,
    XF_AY,
    XF_GYRO,
    XF_GYRO_SPIKE,
    XF_SCALE,
    XF_STEER,
    XF_STEER_OFS,
    XF_YAW_LOST,
)
from vecu.ecu.runtime.integrity import OFS_AX, OFS_AY, OFS_GYRO, monitored_offsets
from vecu.ecu.runtime.iomap import (
    N_QUALITY,
    O_ACCEL_FAULT,
    O_GYRO_FAULT,
    O_OFS,
    O_OFS_FLAG,
    O_OFS_LEARNT,
    O_Q,
    O_QVAL,
    O_SCALE_FAULT,
    O_SCALE_UNSURE,
    O_SENSOR_FAULT,
    O_STEER_FAULT,
    O_SUM_FAULT,
    O_TURNS,
    O_WS_FAULT,
    QI_BETA,
    QI_FX,
    QI_FY,
    QI_FZ,
    QI_R,
    QI_T,
    QI_VX,
    QI_VY,
    QI_YAW,
    QUALITY_ORDER,
)
from vecu.ecu.runtime.pending import (
    PEND_AX,
    PEND_AXLE,
    PEND_AY,
    PEND_GYRO,
    PEND_SCALE,
    PEND_STEER,
)
from vecu.ecu.runtime.slots import (
    C_AXLE_FLAG,
    C_CYCLES,
    C_HELD,
    C_INCONSISTENT,
    C_OFFSET_FLAGS,
    C_PENDING,
    C_QUALITY_CYCLES,
    C_SCALE_UNSURE,
    C_SETTLE_UNTIL,
    C_SPIKE_UNTIL,
    C_SUM_FAULT,
    C_XFLAGS,
    G_MODE,
)
from vecu.ecu.runtime.steps import HELD_AX, HELD_AY, HELD_STEER

Q_VALID = 0
Q_DEGRADED = 1
Q_INVALID = 2
# ekf mode: standard deviations above which an estimate is DEGRADED. The filter's noise model
# is conservative (its steady-state deviations on the shipped runs: Vx 0.02 m/s, Vy 0.025 m/s,
# r 0.005 rad/s, Fx, Fy 230-270 N, T 70-100 N m, where the errors measured are 3-5x smaller):
# these limits are ~2.5x those levels, so they flag a filter that lost information (long
# coasting, a wheel rejected for long), not its normal state.
SD_VX = 0.1  # [m/s]
SD_VY = 0.1  # [m/s]
SD_R = 0.015  # [rad/s]
SD_F = 650.0  # [N]
SD_T = 250.0  # [N m]
WS_OK, WS_SPIKE, WS_INCONSISTENT, WS_FRONT_REAR = 0, 1, 2, 3
GYRO_OK, GYRO_SPIKE, GYRO_INCONSISTENT, GYRO_YAW_LOST = 0, 1, 2, 3
assert len(QUALITY_ORDER) == N_QUALITY


@kernel
def _lower(q, i: int, code: int) -> None:
    if code > q[i]:
        q[i] = code


@kernel
def _gyro_wrong(q) -> None:
    """The gyro cannot be trusted: its yaw rate and yaw angle INVALID, the lateral DEGRADED."""
    _lower(q, QI_R, Q_INVALID)
    _lower(q, QI_YAW, Q_INVALID)
    _lateral_degraded(q, False)


@kernel
def _lateral_degraded(q, loads: bool) -> None:
    """Vy, sideslip and the lateral forces DEGRADED (and the loads, with ``loads``)."""
    for i in (QI_VY, QI_BETA):
        _lower(q, i, Q_DEGRADED)
    for k in range(4):
        _lower(q, QI_FY + k, Q_DEGRADED)
        if loads:
            _lower(q, QI_FZ + k, Q_DEGRADED)


@kernel
def _fx_and_torques(q, code: int) -> None:
    """Every longitudinal force and torque lowered to ``code``."""
    for k in range(4):
        _lower(q, QI_FX + k, code)
        _lower(q, QI_T + k, code)


@kernel
def _longitudinal_degraded(q) -> None:
    """Vx, the longitudinal forces, torques and loads DEGRADED (an ax that is not right)."""
    _lower(q, QI_VX, Q_DEGRADED)
    _fx_and_torques(q, Q_DEGRADED)
    for k in range(4):
        _lower(q, QI_FZ + k, Q_DEGRADED)


@kernel
def _pending(c, q, mode: int) -> None:
    """Checks on their way to a verdict (``pending``): what rests on the sensor DEGRADED."""
    pend = c[C_PENDING]
    if pend & PEND_GYRO:
        _lower(q, QI_R, Q_DEGRADED)
        _lower(q, QI_YAW, Q_DEGRADED)
        _lateral_degraded(q, False)
        if mode == ob.MODE_EKF:  # its Vx takes the gyro in (r Vy in dVx/dt, the wheels' r E):
            # measured, a 5 deg/s gyro offset from 2 s in a sine with dwell, vehicle 2: Vx 0.10
            # m/s off VALID while the gyro was pending, fault-free 0.040
            _lower(q, QI_VX, Q_DEGRADED)
    if pend & PEND_AY:
        _lateral_degraded(q, True)
    if pend & PEND_AX:
        _longitudinal_degraded(q)
    if pend & PEND_STEER:  # what XF_STEER lowers, a step less
        _lateral_degraded(q, False)
        _fx_and_torques(q, Q_DEGRADED)
        if mode != ob.MODE_EKF:  # their yaw runs on the steering's forces (XF_STEER below)
            _lower(q, QI_R, Q_DEGRADED)
            _lower(q, QI_YAW, Q_DEGRADED)
    if pend & PEND_SCALE:
        for i in (QI_VX, QI_VY, QI_BETA):
            _lower(q, i, Q_DEGRADED)
        if mode != ob.MODE_EKF:  # their yaw and forces rest on Vx (measured, a 3 % step of
            # every wheel: paper yaw 9.6x, Fy 2.0x; extended Fx 1.9x, Fy 3.4x, torques 4.2x)
            _lower(q, QI_R, Q_DEGRADED)
            _lower(q, QI_YAW, Q_DEGRADED)
            _lateral_degraded(q, False)
            _fx_and_torques(q, Q_DEGRADED)
    axles = pend & (PEND_AXLE | PEND_AXLE << 1)
    if axles:
        # every wheel's, not the axle's alone: the observer's Vx carries one wheel's error into
        # every wheel's slip (measured, ekf, RR 1.5 % fast in a hard braking: pending after
        # 0.2 s, named after 0.73 s, the front torques 76 N m RMS off VALID meanwhile against
        # 38 before the onset; integrity bench, the wheel faults' MISS cells 14 -> 10)
        _lower(q, QI_VX, Q_DEGRADED)
        _fx_and_torques(q, Q_DEGRADED)
    if axles == PEND_AXLE | PEND_AXLE << 1:
        # both axles (a step of one, ``axlestep``; a swap, ``wheelswap``): the wheels' yaw
        # rates and slips disagree with the kinematics, and the ekf takes it into Vy (measured,
        # the rear axle 3 % fast from 2 s in a sine with dwell, vehicle 1: Vy 1.02 m/s off
        # VALID in the 1.16 s before the verdict, fault-free 0.057)
        _lower(q, QI_VY, Q_DEGRADED)
        _lower(q, QI_BETA, Q_DEGRADED)


@kernel
def _cross_checks(io, c, out_val, q, mode: int) -> bool:
    """The cross-checks' rules (module docstring) and their ECU_DIAG signals."""
    xf = c[C_XFLAGS]
    gyro = GYRO_OK
    if xf & XF_YAW_LOST:
        gyro = GYRO_YAW_LOST
        _lower(q, QI_YAW, Q_INVALID)
    if xf & XF_GYRO_SPIKE:
        gyro = GYRO_SPIKE
        _lower(q, QI_R, Q_DEGRADED)
    if xf & XF_GYRO:
        gyro = GYRO_INCONSISTENT
        _gyro_wrong(q)
    if xf & XF_STEER_OFS:
        _lateral_degraded(q, False)
    if xf & XF_AY:
        # out of the ekf's force balance, ay also held Fx to the tires (measured: ay out for a
        # braking in a turn, Fx 0.22-0.31 relative, torque 57-78 N m RMS): not VALID
        _lateral_degraded(q, True)
        _fx_and_torques(q, Q_DEGRADED)
    if xf & XF_AX:
        _longitudinal_degraded(q)
    held = c[C_HELD]  # a step held out of the filter this cycle (``steps``)
    if held & HELD_AY:
        _lateral_degraded(q, True)
    if held & HELD_AX:
        _longitudinal_degraded(q)
    if held & HELD_STEER:
        _lateral_degraded(q, False)
    _pending(c, q, mode)
    if xf & XF_STEER:
        for i in (QI_VY, QI_BETA):
            _lower(q, i, Q_INVALID)
        if mode != ob.MODE_EKF:  # no gyro in their yaw: it runs on the substitute's forces
            _lower(q, QI_R, Q_DEGRADED)  # (measured, paper mode: yaw 0.48 -> 2.2 deg VALID)
            _lower(q, QI_YAW, Q_DEGRADED)
        for k in range(4):
            _lower(q, QI_FY + k, Q_INVALID)
        _fx_and_torques(q, Q_DEGRADED)
    if xf & XF_AXLES:
        _lower(q, QI_VX, Q_INVALID)
        for i in (QI_VY, QI_BETA):
            _lower(q, i, Q_DEGRADED)
        _fx_and_torques(q, Q_INVALID)
        for k in range(4):
            out_val[io[O_WS_FAULT + k]] = WS_FRONT_REAR
    if c[C_AXLE_FLAG] + c[C_AXLE_FLAG + 1] > 0:
        # an axle out: the other axle's torques and Fx rest on half the wheel information and
        # the brake / drive split (measured: a rear axle out, the front Fx 2000 N off at the
        # end of a braking to 5 m/s): not VALID
        _lower(q, QI_VX, Q_DEGRADED)
        _fx_and_torques(q, Q_DEGRADED)
    if c[C_SCALE_UNSURE] > 0:  # ay = r v off, unnamed (``speedscale``): a tire or the gyro
        _lower(q, QI_VX, Q_DEGRADED)
        _lower(q, QI_YAW, Q_DEGRADED)
    if xf & XF_SCALE:
        _lower(q, QI_VX, Q_INVALID)
        for i in (QI_VY, QI_BETA):
            _lower(q, i, Q_DEGRADED)
    out_val[io[O_SCALE_FAULT]] = 1.0 if xf & XF_SCALE else 0.0
    out_val[io[O_SCALE_UNSURE]] = 1.0 if c[C_SCALE_UNSURE] > 0 else 0.0
    if c[C_CYCLES] < c[C_SETTLE_UNTIL]:
        for i in range(QI_FZ):
            _lower(q, i, Q_DEGRADED)
    out_val[io[O_GYRO_FAULT]] = gyro
    out_val[io[O_ACCEL_FAULT]] = 1.0 if xf & (XF_AX | XF_AY) else 0.0
    out_val[io[O_STEER_FAULT]] = 1.0 if xf & (XF_STEER | XF_STEER_OFS) else 0.0
    return xf != 0


@kernel
def apply_quality(valid: bool, io, x, y, c, cfg, out_val, q) -> None:
    """Quality codes into q (N_QUALITY, scratch) and the output values (module docstring)."""
    cyc = c[C_CYCLES]
    for i in range(N_QUALITY):
        q[i] = Q_VALID
    mode = np.int64(cfg[G_MODE])
    if valid and y[ob.CONVERGED] < 0.5:
        for i in range(N_QUALITY):
            if i < QI_FZ:
                _lower(q, i, Q_DEGRADED)
    sensor_fault = False
    wheel_out = False
    for k in range(4):
        ws = WS_OK
        if cyc < c[C_SPIKE_UNTIL + k]:
            ws = WS_SPIKE
            _lower(q, QI_T + k, Q_DEGRADED)
            _lower(q, QI_FX + k, Q_DEGRADED)
        if c[C_INCONSISTENT + k] > 0 or c[C_AXLE_FLAG + k // 2] > 0:
            ws = WS_INCONSISTENT
            wheel_out = True
            for base in (QI_T, QI_FX, QI_FY):
                _lower(q, base + k, Q_INVALID)
            for i in (QI_VX, QI_VY, QI_BETA):
                _lower(q, i, Q_DEGRADED)
        if ws != WS_OK:
            sensor_fault = True
        out_val[io[O_WS_FAULT + k]] = ws
        if valid and y[ob.QUALITY + k] == ob.Q_PAST_PEAK:
            for base in (QI_T, QI_FX, QI_FY):
                _lower(q, base + k, Q_DEGRADED)
    if wheel_out:
        # three wheels: the others' torques and Fx rest on the brake / drive pattern with one
        # wheel less (measured: RR 3 % off and out, braking in a turn, vehicle 1, ekf: the
        # other wheels' Fx 0.041 -> 0.091 relative, torque 14 -> 42 N m RMS): not VALID
        _fx_and_torques(q, Q_DEGRADED)
    flags = c[C_OFFSET_FLAGS]
    if flags & OFS_GYRO:
        _gyro_wrong(q)
    if flags & OFS_AY:
        _lateral_degraded(q, True)
    if flags & OFS_AX:
        _longitudinal_degraded(q)
    if flags != 0:
        sensor_fault = True
    sensor_fault |= _cross_checks(io, c, out_val, q, mode)
    if mode == ob.MODE_EKF and valid:
        if y[ob.SD_VX] > SD_VX:
            _lower(q, QI_VX, Q_DEGRADED)
        if y[ob.SD_VY] > SD_VY:
            _lower(q, QI_VY, Q_DEGRADED)
            _lower(q, QI_BETA, Q_DEGRADED)
        if y[ob.SD_R] > SD_R:
            _lower(q, QI_R, Q_DEGRADED)
        for k in range(4):
            if y[ob.SD_FX + k] > SD_F:
                _lower(q, QI_FX + k, Q_DEGRADED)
            if y[ob.SD_FY + k] > SD_F:
                _lower(q, QI_FY + k, Q_DEGRADED)
            if y[ob.SD_T + k] > SD_T:
                _lower(q, QI_T + k, Q_DEGRADED)
    sums = c[C_SUM_FAULT]  # the forces against the laws they obey (``consistency``)
    if sums & SUM_FX:
        _fx_and_torques(q, Q_DEGRADED)
    if sums & SUM_FY:
        _lateral_degraded(q, False)
    if sums & SUM_FZ:
        for k in range(4):
            _lower(q, QI_FZ + k, Q_DEGRADED)
    for i in range(3):
        out_val[io[O_SUM_FAULT + i]] = 1.0 if (sums >> i) & 1 else 0.0
    for i in range(3):
        out_val[io[O_OFS_FLAG + i]] = 1.0 if (flags >> i) & 1 else 0.0
    out_val[io[O_OFS_LEARNT]] = 1.0 if (mode == ob.MODE_EKF and y[ob.OFS_LEARNT] > 0.5) else 0.0
    ofs = monitored_offsets(x, y, mode)
    for i in range(3):
        out_val[io[O_OFS + i]] = ofs[i] if (ofs[i] != 0.0 and math.isfinite(ofs[i])) else np.nan
    out_val[io[O_SENSOR_FAULT]] = 1.0 if sensor_fault else 0.0


@kernel
def finish_quality(io, c, out_val, q) -> None:
    """Estimates already NaN are INVALID; INVALID ones are sent NaN; counts the worst code."""
    worst = 0
    for i in range(N_QUALITY):
        slot = io[O_QVAL + i]
        if math.isnan(out_val[slot]):
            q[i] = Q_INVALID
        if q[i] == Q_INVALID:
            out_val[slot] = np.nan
            if i == QI_YAW:
                out_val[io[O_TURNS]] = np.nan
        out_val[io[O_Q + i]] = q[i]
        if q[i] > worst:
            worst = int(q[i])
    c[C_QUALITY_CYCLES + worst] += 1
