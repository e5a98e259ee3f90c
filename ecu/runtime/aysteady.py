"""ay against r v in steady turns: an offset of the lateral accelerometer that the transient
limits let through.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``). The ay check
there allows for dVy/dt (0.15-0.3 |ay| plus v |dr/dt|: a lane change's dVy/dt is ~1 m/s^2),
so an ay offset of 1 m/s^2 arising in a turn went unseen: the ekf's lateral forces carried
M x 1 m/s^2 (Fy 550 N, Fz 330 N off on a wheel, braking in a turn, vehicle 2, all sent
VALID). In a steady turn dVy/dt is zero and ay = r v up to the roll's gravity (removed with
the vehicle file's roll gradient, as crosscheck does) and the offset the straight-driving
monitor learnt (integrity's I_OFS + 1). So, while the turn is steady (|r v| beyond
EVIDENCE_AY, |dr/dt| below EVIDENCE_DRDT, |r v| below AYS_MAX_G, not at the friction limit):
    res = ay - (1 + g k_roll) r v - ay offset learnt straight     (an offset reads whole)
low-passed over AYS_TAU from the turn's first steady sample; after AYS_TIME of steady turning,
beyond AYS_FLOOR + AYS_REL |r v|: ay is out (the caller flags ACCEL_FAULT and substitutes),
until a steady turn shows it below half of that.
Measured fault-free (every shipped scenario, vehicles 1 and 2, realistic sensors, ekf mode):
|res| 0.14 m/s^2 at worst (a quarter of the floor); an offset arising in a steady turn is
named ~0.3 s after it. The floor is above what a
road's bank puts in ay (g sin of a superelevation up to ~6 %: the accelerometer reads the
tires' specific force, which is what the forces need, but r v does not): an ay offset smaller
than ~0.6 + 0.05 |ay| m/s^2 in a turn is not told from a banked curve here.
Judged only for a calibrated vehicle (an [estimator] section: its roll gradient), as the
speed-scale check. Float states in ``x[X_INTEG + I_AYS*]`` (``integrity_slots``).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.runtime.integrity_slots import I_AYS, I_AYS_BAD, I_AYS_T
from vecu.ecu.runtime.residual import DT, lowpass

AYS_TAU = 0.15  # [s]
AYS_TIME = 0.3  # [s] of steady turning before it judges
AYS_FLOOR = 0.6  # [m/s^2]
AYS_REL = 0.05  # [-] of |r v|
AYS_MAX_G = 0.6  # [g] |r v| beyond: the tires' own lateral slip grows, not judged


@kernel
def ay_steady(x, g: int, residual: float, rv: float, steady: bool, g_acc: float) -> bool:
    """True while ay disagrees with r v over steady turns (module docstring); x[g + ...] holds
    the states. ``residual`` is ay - tilt r v less the offset learnt straight."""
    was = x[g + I_AYS_BAD] != 0.0
    if not (steady and abs(rv) < AYS_MAX_G * g_acc):
        x[g + I_AYS_T] = 0.0
        return was
    if x[g + I_AYS_T] == 0.0:
        x[g + I_AYS] = residual  # the turn's first steady sample: no low-pass lag
    else:
        lowpass(x, g + I_AYS, residual, DT / AYS_TAU)
    x[g + I_AYS_T] += DT
    if x[g + I_AYS_T] < AYS_TIME:
        return was
    lim = AYS_FLOOR + AYS_REL * abs(rv)
    res = abs(x[g + I_AYS])
    bad = res > 0.5 * lim if was else res > lim
    x[g + I_AYS_BAD] = 1.0 if bad else 0.0
    return bad
