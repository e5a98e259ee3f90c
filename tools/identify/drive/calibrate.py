"""Calibration from a drive: every fit in order, every parameter with its source and sigma.

``calibrate(drives, sheet)`` runs ``kinematics.fit_straight`` (radii, gyro and ay offsets),
``lateral.fit_lateral`` (cornering stiffness and dVy/dt), ``tilt.fit_tilt`` (pitch, ABS age,
roll, imu_gravity), ``slip.fit_slip`` (slip stiffness, brake balance) and ``curve.fit_curve``
(the longitudinal tire curve, where the drive brakes firmly), then fills what the
drive could not show from the sheet and the priors (``priors``). Each value is a ``Param``:
where it came from ("drive", "sheet" or "prior"), its uncertainty (1 sigma, in its unit; NaN
where none can be stated) and a note. ``lacks`` says what the drive did not hold and what to
drive to get it; ``checks.mismatches`` compares the drive with the sheet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vecu.tools.cli.errors import UserError
from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.curve import MU_FIRM, PRIOR_SIGMA, UNITS, CurveFit, fit_curve
from vecu.tools.identify.drive.kinematics import StraightFit, fit_straight, prepare
from vecu.tools.identify.drive.lateral import MIN_AY, LateralFit, fit_lateral
from vecu.tools.identify.drive.sheet import Sheet
from vecu.tools.identify.drive.slip import A_LINEAR, A_MIN, SlipFit, axle_rows, fit_slip
from vecu.tools.identify.drive.source import CYCLE_S, DriveTable
from vecu.tools.identify.drive.tilt import TiltFit, fit_tilt

MIN_SECONDS = 5.0  # [s] of moving rows over all drives
DEFAULT_ABS_AGE = 0.006  # [s] (tools.identify.section's default)
PRIOR_BALANCE = 0.65  # [-] front share of a passenger car's brake force (0.6-0.75)
NAN = float("nan")


@dataclass(frozen=True)
class Param:
    value: object  # float, bool or list
    source: str  # "drive", "sheet" or "prior"
    sigma: float = NAN  # 1 sigma in the value's unit
    note: str = ""


@dataclass
class Calibration:
    sheet: Sheet
    params: dict[str, Param]  # "section.key" -> Param
    straight: StraightFit
    lateral: LateralFit
    tilt: TiltFit
    slip: SlipFit
    curve: CurveFit
    seconds: float  # [s] moving rows
    lacks: list[str] = field(default_factory=list)
    drives: list[str] = field(default_factory=list)


def calibrate(drives: Sequence[DriveTable], sheet: Sheet) -> Calibration:
    """Every fit and parameter (module docstring)."""
    st = fit_straight(drives, sheet)
    preps = [prepare(tb, sheet, st.radii, st.r_offset) for tb in drives]
    seconds = sum(int(p.ok.sum()) for p in preps) * CYCLE_S
    if seconds < MIN_SECONDS:
        raise UserError(
            f"the drive holds {seconds:.1f} s above 3 m/s with every input; at "
            f"least {MIN_SECONDS:g} s are needed (see vecu identify --help)"
        )
    lat = fit_lateral(preps, sheet)
    tilt = fit_tilt(preps, lat.dvy, st.ay_offset if st.ay_offset is not None else 0.0)
    rows = axle_rows(preps, sheet, tilt)
    slip = fit_slip(rows)
    balance = slip.balance.value if slip.balance.value is not None else PRIOR_BALANCE
    curve = fit_curve(rows, balance, float(priors.static_loads(sheet).mean()))
    cal = Calibration(
        sheet, {}, st, lat, tilt, slip, curve, seconds, drives=[d.name for d in drives]
    )
    _sheet_params(cal)
    _drive_params(cal)
    return cal


def _sheet_params(cal: Calibration) -> None:
    s, put = cal.sheet, cal.params.__setitem__
    put(
        "vehicle.mass",
        Param(
            s.mass,
            "sheet",
            note="[kg] weighbridge; not observable from the wheel speeds and the IMU",
        ),
    )
    izz_src = "sheet" if s.izz is not None else "prior"
    put(
        "vehicle.izz",
        Param(
            priors.yaw_inertia(s),
            izz_src,
            note="[kg m^2]" + ("" if s.izz else " M lf lr (dynamic index 1)"),
        ),
    )
    put("vehicle.lf", Param(s.lf, "sheet", note=f"[m] from the {s.cg_from}"))
    put("vehicle.lr", Param(s.lr, "sheet", note="[m] wheelbase - lf"))
    put("vehicle.half_track_front", Param(s.track_front / 2, "sheet", note="[m]"))
    put("vehicle.half_track_rear", Param(s.track_rear / 2, "sheet", note="[m]"))
    put(
        "vehicle.cg_height",
        Param(s.cg_height, "sheet", note="[m] an estimate; not observable from the drive"),
    )
    put("vehicle.steering_ratio", Param(s.steering_ratio, "sheet", note="[-]"))
    put(
        "vehicle.drag_area",
        Param(
            s.drag_area or 0.0,
            "sheet" if s.drag_area else "prior",
            note="[m^2]" + ("" if s.drag_area else " 0: drag ignored"),
        ),
    )
    put(
        "wheels.inertia",
        Param(
            priors.wheel_inertia(s),
            "sheet" if s.wheel_inertia else "prior",
            note="[kg m^2]" + ("" if s.wheel_inertia else " 12 kg R^2"),
        ),
    )
    put("estimator.drive_share_front", Param(s.drive_share_front, "sheet", note=f"[-] {s.drive}"))
    put(
        "estimator.rolling_resistance_arm",
        Param(priors.F_RR * s.rolling_radius, "prior", note=f"[m] f_rr R, f_rr = {priors.F_RR}"),
    )
    k_roll = cal.tilt.roll.gradient if cal.tilt.imu_gravity else 0.0
    load = priors.load_coefficients(
        s, k_roll, roll_damping=cal.tilt.roll.damping, pitch_damping=cal.tilt.pitch.damping
    )
    put(
        "estimator.loads",
        Param(
            load,
            "prior",
            note=(
                f"sheet + load transfer: c0 static, M h / (2 L) on axf, M h / (2 E) on ay (roll "
                f"centre {priors.ROLL_CENTRE} m) and ayf (the rest, the roll's lever included), "
                "front "
                f"roll-stiffness share {priors.ROLL_SHARE_FRONT}; the dampers' shares 2 zeta "
                "of the pitch and roll terms; the rest 0"
            ),
        ),
    )


def _drive_params(cal: Calibration) -> None:
    st, lat, tilt, slip, s = cal.straight, cal.lateral, cal.tilt, cal.slip, cal.sheet
    put, lacks = cal.params.__setitem__, cal.lacks
    if st.rows >= 100:
        spread = st.ratio_spread / np.sqrt(max(st.rows / 20, 1.0))
        put(
            "wheels.rolling_radius",
            Param(
                list(st.radii),
                "drive",
                float(spread * s.rolling_radius),
                f"[m] relative: wheel-speed ratios on {st.rows} straight steady rows; scale: "
                f"{st.radius_scale_from}",
            ),
        )
    else:
        put(
            "wheels.rolling_radius",
            Param([s.rolling_radius] * 4, "sheet", note=f"[m] {s.radius_from}"),
        )
        lacks.append(
            "no straight, steady stretch of 1 s: the wheel radii are the sheet's; "
            "cruise straight at a steady 50-100 km/h for 10 s"
        )
    ky = lat.stiffness_y
    if ky is None:
        lacks.append(
            f"no cornering above {MIN_AY:g} m/s^2 (95th percentile "
            f"{lat.ay_p95:.1f}): cornering stiffness from the prior; drive a 0.4 g "
            "circle or sweeps at 60-80 km/h to fit it"
        )
    kx = slip.drive if slip.drive.value is not None else slip.brake
    if kx.value is None:
        lacks.append(
            f"no braking or drive above {A_MIN:g} m/s^2: slip stiffness from the "
            "prior; brake and accelerate firmly (0.2-0.3 g) on a straight"
        )
    cv = cal.curve
    fitted: dict[str, float] = {}
    if ky is not None:
        fitted["stiffness_y"] = ky
    if kx.value is not None:
        fitted["stiffness_x"] = kx.value
    if cv.values is not None:
        fitted |= cv.values
    else:
        lacks.append(
            f"no straight braking with a tire beyond {MU_FIRM:g} of its load "
            f"({cv.firm_rows} rows): the longitudinal tire curve's shape and friction peak "
            "from the prior; brake firmly once on a dry straight (0.8 g from 100 km/h, as "
            "the plant's hard_braking_stop scenario)"
        )
    tire = priors.tire_coefficients(s, fitted)
    peak = (
        f"friction peak {tire['peak_x']:.2f} from the drive (to |mu| {cv.mu_max:.2f}), "
        f"{tire['peak_y']:g} lateral (prior)"
        if cv.values is not None
        else f"friction peak {tire['peak_x']:g} / {tire['peak_y']:g} (the drive never reaches it)"
    )
    put(
        "estimator.tire",
        Param(
            tire,
            "prior",
            note=(
                "generic passenger-car shape on dry asphalt (tools/identify/drive/priors.py), "
                + peak
            ),
        ),
    )
    if ky is not None:
        put(
            "estimator.tire.stiffness_y",
            Param(
                ky,
                "drive",
                lat.sigma,
                (
                    f"[1/rad] yaw response of a two-track model, RMS {lat.rms:.4f} rad/s, "
                    "cornering to "
                    f"{lat.ay_p95:.1f} m/s^2"
                ),
            ),
        )
    else:
        put(
            "estimator.tire.stiffness_y",
            Param(tire["stiffness_y"], "prior", tire["stiffness_y"] * priors.TIRE_PRIOR_SHARE),
        )
    if cv.values is not None:
        for key, value in cv.values.items():
            put(
                f"estimator.tire.{key}",
                Param(
                    value,
                    "drive",
                    cv.sigmas[key],
                    f"{UNITS[key]} pure-slip curve, MAP fit on {cv.rows} straight braking and "
                    f"drive rows ({cv.firm_rows} beyond |mu| {MU_FIRM:g}, RMS {cv.rms:.3f}) "
                    "with the prior",
                ),
            )
    else:
        for key in ("peak_x", "shape_x", "curvature_x"):
            note = f"{UNITS[key]} no firm straight braking in the drive"
            put(f"estimator.tire.{key}", Param(tire[key], "prior", PRIOR_SIGMA[key], note))
        if kx.value is not None:
            how = "driven axle against the free one" if kx is slip.drive else "braking slips"
            note = f"[1/unit slip] {how}, {kx.rows} rows"
            put("estimator.tire.stiffness_x", Param(kx.value, "drive", kx.sigma, note))
        else:
            sigma = tire["stiffness_x"] * priors.TIRE_PRIOR_SHARE
            put("estimator.tire.stiffness_x", Param(tire["stiffness_x"], "prior", sigma))
    put(
        "estimator.tire.camber_roll",
        Param(
            tire["camber_roll"],
            "prior",
            0.5 * tire["camber_roll"],
            f"[1/rad] {priors.CAMBER_PER_STIFFNESS:g} x stiffness_y: no drive shows it "
            "(only a sideslip reference would)",
        ),
    )
    b = slip.balance
    if b.value is not None:
        put(
            "estimator.brake_balance_front",
            Param(
                b.value,
                "drive",
                b.sigma,
                (
                    f"[-] the axles' slips while braking ({b.rows} rows, to "
                    f"{min(slip.max_decel, A_LINEAR):.1f} m/s^2)"
                ),
            ),
        )
    else:
        put("estimator.brake_balance_front", Param(PRIOR_BALANCE, "prior", 0.05, "[-]"))
        lacks.append(
            f"no braking above {A_MIN:g} m/s^2: brake balance from the prior; brake "
            "firmly a few times on a straight"
        )
    if tilt.abs_age is not None:
        put(
            "estimator.abs_age",
            Param(
                tilt.abs_age,
                "drive",
                tilt.abs_age_sigma,
                "[s] lag of the free axle's dV/dt behind ax",
            ),
        )
    else:
        put("estimator.abs_age", Param(DEFAULT_ABS_AGE, "prior", 0.003, "[s]"))
    put("estimator.imu_gravity", Param(tilt.imu_gravity, "drive", note=tilt.gravity_note))
    for axis, fit in (("roll", tilt.roll), ("pitch", tilt.pitch)):
        if fit.source == "prior":
            lacks.append(f"{axis}: {fit.note}; {axis} from the prior")
        dyn = "prior" if fit.source == "prior" or fit.note else "drive"
        put(
            f"estimator.suspension.{axis}_gradient",
            Param(
                fit.gradient,
                fit.source,
                fit.gradient_sigma,
                f"[rad per m/s^2] IMU minus kinematics, {fit.rows} rows"
                if fit.source == "drive"
                else "[rad per m/s^2]",
            ),
        )
        put(
            f"estimator.suspension.{axis}_frequency",
            Param(fit.frequency, dyn, note=f"[rad/s] {fit.note}"),
        )
        put(f"estimator.suspension.{axis}_damping", Param(fit.damping, dyn, note="[-]"))
    put(
        "extra.yaw_rate_offset",
        Param(
            st.r_offset,
            "drive",
            note=(f"[rad/s] gyro offset ({st.r_offset_from}); not a key: the ekf learns it"),
        ),
    )
    if st.ay_offset is not None:
        put(
            "extra.ay_offset",
            Param(st.ay_offset, "drive", note="[m/s^2] on straight rows; the ekf learns it"),
        )
    if tilt.pitch.source == "drive":
        put(
            "extra.ax_offset",
            Param(
                tilt.pitch.offset,
                "drive",
                note="[m/s^2] intercept of the pitch fit; the ekf learns it",
            ),
        )
