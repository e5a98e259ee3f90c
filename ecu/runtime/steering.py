"""The steering against the yaw rate: its zero offset learnt while straight, its sign and
scale judged in turns.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``), on the held
inputs u of the cycle, after the gyro's stage (r: the yaw rate taken, the wheels' when the
gyro is out) and with d_kin = L r / v, the road-wheel angle the yaw rate implies:
    offset    while straight and steady (|r| < STRAIGHT_R less the gyro offset integrity's
              monitor sees, |ay| < STRAIGHT_AY, |dr/dt| and |d delta/dt| small) the zero
              offset d - L r / v is learnt (STEER_OFS_TAU, from its first sample) and, beyond
              STEER_OFS_MIN, taken off the road-wheel angles up to G_OFS_STEER of steering
              wheel; beyond that the caller flags STEER_FAULT. Until STEER_OFS_START of
              straight driving is seen it is not known, and the ekf mode learns no offset.
    sign and  d - L r / v beyond
    scale         lim_d = G_STEER_LIMIT + 0.5 |L r / v| + 0.003 |ay| + 0.03 |dr/dt|
              (the understeer of a car up to 0.003 rad per m/s^2), judged as every residual
              (``residual.judge``): a flipped sign or a gross scale (seen in a turn); the
              steering is out, u's angles := L r / v.
Measured fault-free (shipped scenarios x vehicles 1 and 2, realistic sensors): the slow
residual at most 0.56 of lim_d, the fast 0.20 of its limit. Not seen: a sign flip below ~8 deg
of steering wheel, a scale error under ~30 %. Float states in ``x[X_INTEG + I_*]``
(``integrity_slots``).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.params import P_LF, P_LR, P_STEER_RATIO
from vecu.ecu.runtime.integrity_slots import (
    I_D_PREV,
    I_DDT,
    I_DOFS,
    I_DOFS_T,
    I_DRES,
    I_GYRO_OFS,
    I_STEER_STEP,
)
from vecu.ecu.runtime.pending import STEER_PENDING
from vecu.ecu.runtime.residual import DT, judge, rate, share
from vecu.ecu.runtime.slots import G_OFS_STEER, G_STEER_LIMIT
from vecu.ecu.runtime.speedscale import STEADY_DRDT, lowpass
from vecu.ecu.runtime.steps import SEED_STEER, seed_residual

STRAIGHT_R = 0.005  # [rad/s] |yaw rate| below which the steering offset is learnt
STRAIGHT_AY = 0.3  # [m/s^2]
TURN_R = 0.05  # [rad/s] |yaw rate| above which the steering's sign and scale are judged
STEADY_DDELTA = 0.003  # [rad/s] |d delta/dt| (smoothed) below which the steering is steady
EVIDENCE_DRDT = 0.1  # [rad/s^2] |dr/dt| below which a turn is steady enough to clear a flag
STEER_OFS_TAU = 0.2  # [s] low-pass of the steering's zero offset (from its first straight sample)
STEER_OFS_MIN = 5e-4  # [rad] of road-wheel angle (~0.5 deg of steering wheel): a smaller learnt
# offset is the car's own straight-ahead angle, which the ekf's model agrees with (measured:
# taking off the 1.7e-4 rad learnt fault-free cost the ekf 0.57 deg of yaw: v d / L leaks into
# its gyro offset)
STEER_EXPLAINED = 0.3  # [-] of the steering's limit: a step whose residual is back within it
# was the driver's (a sign flipped at 2 deg of road-wheel angle in a double lane change read
# 0.86 of it when taken, and passed its limit 0.4 s later; fault-free no step is held)
STEER_OFS_START = 0.05  # [s] straight driving seen before it is taken off the angles: the ekf
# learns its gyro offset only with the steering near zero, and a steering offset it does not
# know leaks into it (measured: 3 deg taken off after 0.2 s still cost 0.6 deg of yaw)


@kernel
def check_steering(u, x, p, cfg, g: int, a: float, seed: int, r_ref: float, v: float,
                   drdt: float, gyro_bad: bool, moving: bool, was_bad: bool):  # fmt: skip
    """The steering's stage (module docstring); its offset taken off and its substitute in
    u. Returns (the offset is beyond G_OFS_STEER, the offset is not known yet, the steering
    is out, how far it is on its way there for ``pending.mark``: 0 when out or not moving)."""
    wb = p[P_LF] + p[P_LR]
    d_kin = wb * r_ref / max(abs(v), 1.0)
    # straight and steady: a turn-in (the yaw rate lags the steering) is not an offset
    ddt = abs(rate(x, g + I_D_PREV, g + I_DDT, u[ob.DELTA]))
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
    beyond = abs(ofs) > limit_ofs
    if beyond:
        ofs = limit_ofs if ofs > 0.0 else -limit_ofs
    unknown = x[g + I_DOFS_T] < STEER_OFS_START
    if not unknown and abs(ofs) > STEER_OFS_MIN:  # learnt: taken off
        u[ob.DELTA + 0] -= ofs
        u[ob.DELTA + 1] -= ofs
    bad = was_bad
    pend = 0.0
    if moving:
        lim_d = cfg[G_STEER_LIMIT] + 0.5 * abs(d_kin) + 0.003 * abs(u[ob.AY]) + 0.03 * drdt
        if seed & SEED_STEER:
            seed_residual(x, g + I_DRES, u[ob.DELTA] - d_kin)
        bad = judge(
            x, g + I_DRES, u[ob.DELTA] - d_kin, a, lim_d, was_bad,
            abs(r_ref) > TURN_R and drdt < EVIDENCE_DRDT,
        )  # fmt: skip
        near = share(x, g + I_DRES, lim_d)
        # a step of it (``steps``) pends until its residual is back within STEER_EXPLAINED
        # of its limit (a steering that moved so) or it is named; else beyond 0.75 of it
        if seed & SEED_STEER:
            x[g + I_STEER_STEP] = 1.0
        if bad or near < STEER_EXPLAINED:
            x[g + I_STEER_STEP] = 0.0
        pend = 1.0 if x[g + I_STEER_STEP] != 0.0 else STEER_PENDING * near
    else:
        x[g + I_STEER_STEP] = 0.0
    if bad:
        u[ob.DELTA + 0] = d_kin
        u[ob.DELTA + 1] = d_kin
        pend = 0.0
    return beyond, unknown, bad, pend
