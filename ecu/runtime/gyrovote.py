"""The gyro outvoted: two witnesses, ay and the wheels' yaw rate, agree against it.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``), on their
low-passed residuals in ``x[X_INTEG + I_*]`` (``integrity_slots``): r_g - r_f and r_g - r_r
(I_GF, I_GR: the gyro against the front and rear axles' yaw rates) and ay / tilt - r_g v (I_AYR).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.runtime.integrity_slots import I_AYR, I_GF, I_GR

# The gyro outvoted (``outvoted``): the gyro and the wheels' yaw rate r_w apart by more than a
# limit, ay against r_g v as far, and ay agreeing with r_w v within this share of that gap: the
# gyro is out, not ay. Judged in steady turning with its own limit VOTE_FLOOR + VOTE_REL |r_w|
# (no slip allowance: two witnesses agree; not while ay is out or held), and with
# G_GYRO_LIMIT when ay's own check trips (measured: a gyro offset of 5 deg/s in a braking turn,
# vehicle 1, was named ACCEL_FAULT after 1.2 s, the gyro after 3.1 s, its yaw angle 15 deg off
# sent VALID meanwhile). The limit: on every shipped scenario x vehicles 1, 2 x realistic and
# offsets presets, the vote fired on no fault-free cycle down to 0.02 + 0.03 |r_w|, on 7 at
# 0.015 + 0.04 |r_w|; but a calibration that does not fit the car (the two-track plant, whose
# IMU reads no roll gravity and whose track differs, driven with the multi-body car's file)
# makes ay and the wheels both off the gyro in proportion to r, and at 0.05 |r_w| the gyro
# was named in a braking turn and a calibration drive: VOTE_REL leaves disagreements in
# proportion to r below 15 % to the speed-scale check. A 5 deg/s offset is out after
# 0.4-0.55 s in a steady turn
VOTE_SHARE = 0.5  # [-]
VOTE_FLOOR = 0.02  # [rad/s]
VOTE_REL = 0.15  # [-]


@kernel
def outvoted(x, g: int, v: float, lim: float) -> bool:
    """Two out of three: the gyro and the wheels' yaw rate r_w apart by more than ``lim``
    [rad/s], ay against the gyro as far, and ay agreeing with r_w within VOTE_SHARE of that
    (low-passed residuals: r_g - r_w, and ay / tilt - r_g v over v; ``v`` [m/s] > 0)."""
    a_w = 0.5 * (x[g + I_GF] + x[g + I_GR])  # r_g - r_w
    b_v = x[g + I_AYR] / v  # ay / (tilt v) - r_g
    c_w = b_v + a_w  # ay / (tilt v) - r_w: ay against the wheels
    return abs(a_w) > lim and abs(b_v) > lim and abs(c_w) < VOTE_SHARE * abs(a_w)
