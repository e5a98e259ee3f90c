"""Checks on their way to a verdict: the estimates resting on the sensor are DEGRADED meanwhile.

A cross-check (``crosscheck``: the gyro, ay, ax) or an axle's left/right consistency
(``integrity``) names a sensor only when its low-passed residual crosses its limit, which takes
0.05-1.5 s for a fault of the catalogue's sizes (``docs/INTEGRITY.md``). What the filter sends
meanwhile rests on that sensor: a 1 m/s^2 ay offset moves the loads by 30-40 daN within 0.1 s
and is named after 0.4-2 s (measured, accel_in_turn, vehicle 1, ekf). So a residual beyond
PENDING_SHARE of its limit (``residual.share``: its slow stage over the limit or its fast stage
over FAST_FACTOR times it), and not yet judged beyond, is *pending*, one bit of C_PENDING per
check, set afresh every cycle:

    PEND_GYRO    both axles' yaw rates off the gyro the same way   YAW_RATE, YAW_ANGLE, VY,
                                                                     SIDESLIP, FY_* (ekf: VX)
    PEND_AY      ay - r v                                           VY, SIDESLIP, FY_*, FZ_*
    PEND_AX      ax - dv/dt                                         VX, FX_*, T_*, FZ_*
    PEND_AXLE    bit 3 + axle: that axle's left/right residual      VX, every FX_*, T_* (the
                 (or a step of the axle, ``axlestep``; a swap,    observer's Vx carries a
                 ``wheelswap``)                                   wheel's error into every
                                                                  wheel's slip; both
                                                                  axles: VY, SIDESLIP too)
    PEND_STEER   d - L r / v (``steering``; beyond 0.75 of its      VY, SIDESLIP, FY_*, FX_*,
                 limit), or from a step of the steering             T_* (and YAW_RATE,
                 (``steps``) until its residual is back within      YAW_ANGLE but in the ekf
                 0.3 of its limit or it is named (``steering``)   mode)
    PEND_SCALE   every wheel stepped by one scale in a cycle      VX, VY, SIDESLIP (and
                 (``speedscale.scale_step``), until the turns     YAW_RATE, YAW_ANGLE,
                 judge the scale again or the wheels step back    FY_*, FX_*, T_* but in
                                                                  the ekf mode)
and PEND_AX | PEND_AY together while the IMU's mounting yaw, fitted against the kinematics,
is off (``imuyaw``), and both PEND_AXLE while the axles' mild residuals say two wheels of one
side are swapped (``wheelswap``),

all DEGRADED (``quality``): usable, not within the stated accuracy. A pending check is not a
fault: it sets no SENSOR_FAULT and no ECU_DIAG reason, and the input stays in the filter.
PENDING_SHARE, measured (multi-body plant, realistic sensors; ekf unless named):
    share                 integrity bench MISS    fault-free not VALID   false-alarm campaign
                          cells                   (integrity bench)      DEGRADED
    none                  160                     0.89 % of cycles       ekf 4.8 %, paper 10.7 %
    0.5 (mild axle 0.8)   148                     0.98 %                 ekf 4.9 %, paper 10.7 %
    0.5 (mild axle 0.5)   144                     0.98 %                 ekf 6.2 %, paper 12.0 %
    0.35                  129                     2.3 % (worst 21 %)
    0.25                  118                     6.6 % (worst 65 %)
(the integrity bench: the fault catalogue x the test set x vehicles 1, 2; the campaign: its
192 fault-free runs of the test set over seeds and Monte Carlo cars, before the hard brakings
joined it; flags and INVALID stay 0 in every case). A
fault slow enough to stay under half of a limit for a while is sent VALID meanwhile: a 1 m/s^2
ay offset moves the loads by 30-40 daN within 0.1 s, while ay's residual took 0.5 s to reach
half of its limit in a double lane change and 1.5 s in a sine with dwell (vehicle 1). One that
starts with a step keeps its check pending from the step's cycle (``steps``: STEP_AY_RES,
STEP_AX); a drift does not.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.runtime.slots import C_PENDING

PENDING_SHARE = 0.5  # [-] of a check's limit (module docstring)
# the axles' mild-driving residual (0.45 % limit) pends only beyond 0.8 of it, not half:
# vehicle 3's front axle reads 0.60 of it fault-free (paper_braking_in_turn, realistic), and at
# half it was DEGRADED on 64 % of that run's cycles
MILD_PENDING = PENDING_SHARE / 0.8
PEND_GYRO = 1
PEND_AY = 2
PEND_AX = 4
PEND_AXLE = 8  # bit of the front axle; the rear's is PEND_AXLE << 1
PEND_STEER = 32
PEND_SCALE = 64  # every wheel stepped by one scale, not yet judged in turns (``speedscale``)
# the steering's residual pends only beyond 0.75 of its limit: fault-free its slow stage
# reaches 0.56 (``steering``)
STEER_PENDING = PENDING_SHARE / 0.75


@kernel
def mark(c, bit: int, near: float) -> None:
    """Set ``bit`` of C_PENDING when a check is ``near`` [-] of the way to its verdict
    (``residual.share``) beyond PENDING_SHARE."""
    if near > PENDING_SHARE:
        c[C_PENDING] |= bit


@kernel
def clear(c) -> None:
    """A new cycle: no check pending yet."""
    c[C_PENDING] = 0
