"""Per-wheel tire forces of the CommonRoad multi-body model, for the ground truth.

``vehiclemodels.vehicle_dynamics_mb`` returns only the state derivative; the tire forces it uses
stay inside. The truth needs them per wheel, so this module evaluates the package's own Magic
Formula functions (``vehiclemodels.utils.tire_model``) on the slip quantities that the model
derives from its state (Althoff & Würsching, "CommonRoad: Vehicle Models", 2020, sec. on the
multi-body model: tire load from the tire deflection, wheel-frame speeds, longitudinal slip,
slip angle, camber from the suspension travel). The tests check the result against the model
itself: ``-Iw f_w / R`` of its wheel equation (Fx, exact) and its yaw-moment sum (Fy).

Everything here is in the model's own SAE frame (y right, z down, angles positive to the right);
``plant.models.multibody`` converts to ISO 8855 at its boundary.

State slots used (0-based, CommonRoad numbering minus one):
    2 steering angle, 3 vx, 5 yaw rate, 6 roll, 8 pitch, 10 vy, 11 z sprung,
    13 roll front unsprung, 16 z front unsprung, 18 roll rear unsprung, 21 z rear unsprung,
    23..26 wheel speeds LF RF LR RR
Output (per wheel, order LF RF LR RR = FL FR RL RR): Fx, Fy [N] wheel frame, Fz [N].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from vehiclemodels.utils import tire_model

KINEMATIC_SPEED = 0.1  # [m/s] below this vx the package switches to its kinematic model


def tire_forces(x: Sequence[float], p, fx: np.ndarray, fy: np.ndarray, fz: np.ndarray) -> None:
    """Fill ``fx``, ``fy``, ``fz`` (4 each, SAE wheel frame) from MB state ``x``, params ``p``."""
    delta, vx, r, roll, pitch, vy, z_s = x[2], x[3], x[5], x[6], x[8], x[10], x[11]
    roll_f, z_f, roll_r, z_r = x[13], x[16], x[18], x[21]
    half_f, half_r, rw = 0.5 * p.T_f, 0.5 * p.T_r, p.R_w

    # Vertical loads: tire deflection times the tire spring rate.
    fz[0] = (z_f + rw * (math.cos(roll_f) - 1.0) - half_f * math.sin(roll_f)) * p.K_zt
    fz[1] = (z_f + rw * (math.cos(roll_f) - 1.0) + half_f * math.sin(roll_f)) * p.K_zt
    fz[2] = (z_r + rw * (math.cos(roll_r) - 1.0) - half_r * math.sin(roll_r)) * p.K_zt
    fz[3] = (z_r + rw * (math.cos(roll_r) - 1.0) + half_r * math.sin(roll_r)) * p.K_zt

    if abs(vx) < KINEMATIC_SPEED:  # the package's kinematic switch: no tire forces
        fx[:] = 0.0
        fy[:] = 0.0
        return

    # Wheel-frame longitudinal speeds (negative spin forbidden, as in the package).
    cd, sd = math.cos(delta), math.sin(delta)
    u_w = (
        max((vx + half_f * r) * cd + (vy + p.a * r) * sd, 0.0),
        max((vx - half_f * r) * cd + (vy + p.a * r) * sd, 0.0),
        max(vx + half_r * r, 0.0),
        max(vx - half_r * r, 0.0),
    )
    # Slip angles.
    lat_f = vy + p.a * r - x[14] * (rw - z_f)
    lat_r = vy - p.b * r - x[19] * (rw - z_r)
    alpha = (
        math.atan(lat_f / (vx + half_f * r)) - delta,
        math.atan(lat_f / (vx - half_f * r)) - delta,
        math.atan(lat_r / (vx + half_r * r)),
        math.atan(lat_r / (vx - half_r * r)),
    )
    # Suspension travel and camber.
    base_f = (p.h_s - rw + z_f - z_s) / math.cos(roll) - p.h_s + rw
    base_r = (p.h_s - rw + z_r - z_s) / math.cos(roll) - p.h_s + rw
    z_lf = base_f + p.a * pitch + half_f * (roll - roll_f)
    z_rf = base_f + p.a * pitch - half_f * (roll - roll_f)
    z_lr = base_r - p.b * pitch + half_r * (roll - roll_r)
    z_rr = base_r - p.b * pitch - half_r * (roll - roll_r)
    gamma = (
        roll + p.D_f * z_lf + p.E_f * z_lf**2,
        roll - p.D_f * z_rf - p.E_f * z_rf**2,
        roll + p.D_r * z_lr + p.E_r * z_lr**2,
        roll - p.D_r * z_rr - p.E_r * z_rr**2,
    )
    tp = p.tire
    for k in range(4):
        s = 1.0 - rw * x[23 + k] / u_w[k]
        f0x = tire_model.formula_longitudinal(s, gamma[k], fz[k], tp)
        f0y, mu_y = tire_model.formula_lateral(alpha[k], gamma[k], fz[k], tp)
        fx[k] = tire_model.formula_longitudinal_comb(s, alpha[k], f0x, tp)
        fy[k] = tire_model.formula_lateral_comb(s, alpha[k], gamma[k], mu_y, fz[k], f0y, tp)
