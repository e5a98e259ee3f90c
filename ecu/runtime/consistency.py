"""The estimates against the laws they must obey, in the ECU itself (issue 22 part 3).

Runs inside the compiled cycle after the observer step (``cycle._observe``), every mode, on
the forces of this cycle's estimates and the inputs the modes ran on (u: the accelerometers
as measured, or their substitutes where a cross-check took one out):

    r_x = (sum_k Fx_k - M ax / (1 + g k_pitch)) / (M g)     the tires carry the car's
    r_y = (sum_k Fy_k - M ay / (1 + g k_roll)) / (M g)      acceleration
    r_z = sum_k Fz_k / (M g) - 1                              the loads carry its weight

(Fx, Fy in the wheel frames, as sent; the accelerometers' share of the body's tilt removed
where the vehicle file says the IMU reads it, as ``tools.replay.consistency`` does.) r_x^2
and r_y^2 are low-passed over TAU (a running mean square), r_z likewise; beyond LIMIT_XY
(LIMIT_Z) the estimates that rest on that law are DEGRADED (``quality``: Fx and the torques;
Fy, Vy and the sideslip; Fz) and EST_QUALITY's SUM_FX_FAULT / SUM_FY_FAULT / SUM_FZ_FAULT say
why; a flag clears below half its limit. Judged above V_MIN only, while the observer runs.

Measured (every shipped scenario x vehicles 1 and 2, realistic sensors; the windowed RMS
over TAU at its worst): ekf r_x 0.028, r_y 0.050, r_z 0.012 g: never near the limit, as its
filter fuses M ax and M ay into its forces; paper mode r_y up to 0.168 and extended 0.274 on
vehicle 1 (their Vy there is 0.53-0.63 m/s off, Fy 19-26 %): DEGRADED, not VALID. The limit
is the replay's (``tools.replay.consistency.LIMITS`` reads it from here).

What it cannot see: a wrong mass. Every mode builds its loads from the file's M and the ekf
fuses M ax, so none of these moves with it (``vecu identify --drive`` states the mass is not
observable from wheel speeds and an IMU).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_K_PRESENT, P_KS_PITCH_GRAD, P_KS_ROLL_GRAD
from vecu.ecu.observer.params import P_G, P_M
from vecu.ecu.runtime.integrity_slots import I_SUM_MS
from vecu.ecu.runtime.residual import DT, mean_wheel_speed
from vecu.ecu.runtime.slots import C_SUM_FAULT

TAU = 1.0  # [s] the running mean square's window
LIMIT_XY = 0.08  # [g] RMS of r_x, r_y beyond which the forces do not carry the car
LIMIT_Z = 0.05  # [-] |mean r_z| beyond which the loads do not carry its weight
V_MIN = 3.0  # [m/s] below, not judged (the estimates are not observable there)
SUM_FX, SUM_FY, SUM_FZ = 1, 2, 4  # bits of C_SUM_FAULT


@kernel
def _judge(bits: int, bit: int, value: float, limit: float) -> int:
    """``bits`` with ``bit`` set beyond ``limit``, cleared below half of it (hysteresis)."""
    if value > limit:
        return bits | bit
    if value < 0.5 * limit:
        return bits & ~bit
    return bits


@kernel
def check_consistency(u, x, p, y, c) -> None:
    """The three sums of the module docstring; flags in c[C_SUM_FAULT]."""
    g = ob.X_INTEG
    if abs(mean_wheel_speed(u, p)) < V_MIN:
        return
    mg = p[P_M] * p[P_G]
    grav = p[P_K_GRAV] if p[P_K_PRESENT] == 1.0 else 0.0
    ax = u[ob.AX] / (1.0 + p[P_G] * p[P_KS_PITCH_GRAD] * grav)
    ay = u[ob.AY] / (1.0 + p[P_G] * p[P_KS_ROLL_GRAD] * grav)
    sx = sy = sz = 0.0
    for k in range(4):
        sx += x[ob.FX + k]
        sy += x[ob.FY + k]
        sz += y[ob.FZ + k]
    rx = (sx - p[P_M] * ax) / mg
    ry = (sy - p[P_M] * ay) / mg
    rz = sz / mg - 1.0
    a = DT / TAU
    ms = x[g + I_SUM_MS : g + I_SUM_MS + 3]
    ms[0] += a * (rx * rx - ms[0])
    ms[1] += a * (ry * ry - ms[1])
    ms[2] += a * (rz - ms[2])
    bits = c[C_SUM_FAULT]
    bits = _judge(bits, SUM_FX, math.sqrt(ms[0]), LIMIT_XY)
    bits = _judge(bits, SUM_FY, math.sqrt(ms[1]), LIMIT_XY)
    bits = _judge(bits, SUM_FZ, abs(ms[2]), LIMIT_Z)
    c[C_SUM_FAULT] = bits
