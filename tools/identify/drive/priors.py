"""What the drive cannot show, from physics priors with the data sheet.

Load model ([estimator.loads], basis in ``tools.identify.loads``: c0 + c1 ax + c2 axf + c3 ay
+ c4 ayf + c5 axf'/w_p + c6 ayf'/w_r + c7 ayf|ayf| + c8 axf ayf + c9 h + c10 h'/w_h, per wheel
FL FR RL RR, N and N per m/s^2): a rigid body's load transfer through the suspension, so on
the lagged (filtered) terms and their dampers', the rest 0:

    c0   static wheel load: the sheet's axle load M g lr / L (front), M g lf / L (rear),
         half each side                                                            [N]
    c2   longitudinal transfer per wheel: -M h / (2 L) front, +M h / (2 L) rear    [N s^2/m]
    c3   lateral transfer through the roll centres (geometric, no lag), per wheel:
         -/+ s M h_rc / (2 E_f) front (left -, right +: ay > 0 is a left turn),
         -/+ (1 - s) M h_rc / (2 E_r) rear                                          [N s^2/m]
    c4   lateral transfer through the springs (lagged by the roll filter), per wheel, the
         same with h_e = (h - h_rc)(1 + g k_r) for h_rc: the CG's arm over the roll axis,
         lengthened by the body's roll (k_r the drive's roll gradient)              [N s^2/m]
    c5   the pitch dampers' share, 2 zeta_p c2, and
    c6   the roll dampers', 2 zeta_r c4: the suspension's moment K phi + C phi' of a second-order
         body with phi = k ayf is K k (ayf + 2 zeta ayf' / w), the basis's ayf' / w_r term
         (zeta the drive's damping ratios)

s = ``ROLL_SHARE_FRONT`` the front share of the roll stiffness (a passenger car's anti-roll
bars: 0.5-0.65), h_rc = ``ROLL_CENTRE`` the roll-centre height (0.05-0.3 m on passenger cars).

M [kg], h the sheet's CG height [m], L the wheelbase [m], E the half tracks [m]. The heave
filter keeps the schema's defaults (its terms are 0).

Tire ([estimator.tire], ``ecu.observer.ekf_model.tire_forces``): ``TIRE_PRIOR``, a generic
passenger-car Magic-Formula shape on dry asphalt (friction peak about 1, a 205-225 mm tire),
with the slip and cornering stiffness per load replaced by the drive's fits where it has them;
nominal_load the mean static wheel load; camber_roll ``CAMBER_PER_STIFFNESS`` K_y. Rolling
resistance: ``F_RR`` times the radius.
Yaw inertia (no sheet value): M lf lr (a dynamic index of 1; CommonRoad's cars 0.94-1.0).
"""

from __future__ import annotations

import numpy as np

from vecu.tools.identify.drive.sheet import WHEEL_MASS_PRIOR, G, Sheet

ROLL_SHARE_FRONT = 0.55  # [-]
ROLL_CENTRE = 0.15  # [m]
F_RR = 0.010  # [-] rolling-resistance coefficient of a passenger tire on asphalt
TIRE_PRIOR: dict[str, float] = {
    "peak_x": 1.0,
    "shape_x": 1.6,
    "stiffness_x": 20.0,
    "curvature_x": 0.0,
    "peak_y": 0.95,
    "shape_y": 1.3,
    "stiffness_y": 16.0,
    "curvature_y": 0.0,
    "comb_bx": 10.0,
    "comb_cx": 1.0,
    "comb_by": 7.0,
    "comb_cy": 1.0,
    "load_peak_x": -0.05,
    "load_peak_y": -0.05,
    "load_stiffness_y": -0.1,
    "camber_roll": 0.0,
}
# camber thrust per load per rad of body roll, over the cornering stiffness per load: a
# radial passenger tire's camber stiffness is ~5-10 % of its cornering stiffness (0.08 taken)
# and an independent suspension leaves ~0.7-0.9 of the body's roll as the wheel's camber to
# the road (0.8 taken). No drive shows it: it moves every wheel's lateral force by the same
# share of its load, so the yaw response cannot see it, only the sideslip (measured: the ekf
# on CommonRoad vehicle 2 with 0 in its place, Vy 0.59 m/s off in a sine with dwell, 0.10
# with the truth-fitted value, which is 0.064 of that car's own stiffness)
CAMBER_PER_STIFFNESS = 0.08 * 0.8
# stated uncertainty of the prior (1 sigma, share of the value) for the report
TIRE_PRIOR_SHARE = 0.3
# physical range of the stiffness per unit load of passenger tires [1/unit slip], [1/rad]
STIFFNESS_RANGE = {"stiffness_x": (8.0, 40.0), "stiffness_y": (6.0, 35.0)}


def static_loads(sheet: Sheet) -> np.ndarray:
    """(4,) static wheel loads FL FR RL RR [N]."""
    f, r = sheet.front_axle_load / 2.0, sheet.rear_axle_load / 2.0
    return np.array([f, f, r, r])


def load_coefficients(
    sheet: Sheet,
    roll_gradient: float = 0.0,
    share: float = ROLL_SHARE_FRONT,
    roll_damping: float = 0.0,
    pitch_damping: float = 0.0,
) -> np.ndarray:
    """(4, 11) coefficients of the load model (module docstring); ``roll_gradient`` k_r
    [rad per m/s^2] (0: a rigid body); the dampers' shares from the drive's roll and pitch
    damping ratios (0: none)."""
    c = np.zeros((4, 11))
    c[:, 0] = static_loads(sheet)
    mh = sheet.mass * sheet.cg_height
    lon = mh / (2.0 * sheet.wheelbase)
    c[:, 2] = (-lon, -lon, lon, lon)
    ef, er = sheet.track_front / 2.0, sheet.track_rear / 2.0
    hrc = min(ROLL_CENTRE, 0.5 * sheet.cg_height)
    for col, height in ((3, hrc), (4, (sheet.cg_height - hrc) * (1.0 + G * roll_gradient))):
        mh = sheet.mass * height
        front, rear = share * mh / (2.0 * ef), (1.0 - share) * mh / (2.0 * er)
        c[:, col] = (-front, front, -rear, rear)
    c[:, 5] = 2.0 * pitch_damping * c[:, 2]
    c[:, 6] = 2.0 * roll_damping * c[:, 4]
    return c


def tire_coefficients(sheet: Sheet, fitted: dict[str, float]) -> dict[str, float]:
    """The 17 keys of [estimator.tire]: the prior with the ``fitted`` keys over it; the
    camber's share from the cornering stiffness (``CAMBER_PER_STIFFNESS``) unless fitted."""
    out = dict(TIRE_PRIOR)
    out.update(fitted)
    if "camber_roll" not in fitted:
        out["camber_roll"] = CAMBER_PER_STIFFNESS * out["stiffness_y"]
    out["nominal_load"] = float(static_loads(sheet).mean())
    return out


def yaw_inertia(sheet: Sheet) -> float:
    """[kg m^2] the sheet's izz or the prior M lf lr."""
    return sheet.izz if sheet.izz is not None else sheet.mass * sheet.lf * sheet.lr


def wheel_inertia(sheet: Sheet) -> float:
    """[kg m^2] the sheet's wheel inertia or the prior ``WHEEL_MASS_PRIOR`` R^2."""
    if sheet.wheel_inertia is not None:
        return sheet.wheel_inertia
    return WHEEL_MASS_PRIOR * sheet.rolling_radius**2


def gravity() -> float:
    """[m/s^2] the gravity the output file states (the ECU's default)."""
    return G
