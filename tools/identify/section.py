"""The fit results as the ``[estimator]`` section of a vehicle file (keys of ekf_params).

``estimator_section(ident, source)`` gives the table (nested dicts in the order of
``ecu.observer.ekf_params``) and the comments ``tools.identify.tomlout.format_section`` writes
beside the keys. [estimator.noise] and [estimator.learning] are not identified: they are the
defaults tuned on the training set (``ekf_params.NOISE`` / ``LEARNING``), written out so that
a user can see and edit them.
"""

from __future__ import annotations

from vecu.ecu.observer.ekf_params import CAMBER_HEAVE_KEYS, LEARNING, NOISE, TIRE_KEYS, WHEELS
from vecu.tools.identify.pipeline import Identification
from vecu.tools.identify.tomlout import format_section

# used when the data cannot give it (no measured wheel speeds): the prototype's tuned value
DEFAULT_ABS_AGE = 0.006  # [s]


def estimator_section(ident: Identification, source: str) -> tuple[dict, dict[str, str]]:
    """(table, comments) of the [estimator] section."""
    s, sens, sp = ident.suspension, ident.sensors, ident.split
    age = sens.abs_age if sens.abs_age is not None else DEFAULT_ABS_AGE
    grav = sens.imu_gravity if sens.imu_gravity is not None else True
    table: dict = {
        "source": source,
        "brake_balance_front": sp.brake.share,
        "drive_share_front": sp.drive.share,
        "abs_age": age,
        "rolling_resistance_arm": sp.rolling.arm,
        "imu_gravity": grav,
        "suspension": {
            "roll_frequency": s.roll.frequency,
            "roll_damping": s.roll.damping,
            "roll_gradient": s.roll.gradient,
            "pitch_frequency": s.pitch.frequency,
            "pitch_damping": s.pitch.damping,
            "pitch_gradient": s.pitch.gradient,
            "heave_frequency": ident.loads.heave[0],
            "heave_damping": ident.loads.heave[1],
        },
        "loads": {w: [float(c) for c in ident.loads.coef[k]] for k, w in enumerate(WHEELS)},
        "tire": {k: float(ident.tire.coef[k]) for k, *_ in TIRE_KEYS + CAMBER_HEAVE_KEYS},
        "noise": {k: default for k, default, *_ in NOISE},
        "learning": {k: default for k, default, *_ in LEARNING},
    }
    gk = "n/a" if sens.gravity_gain is None else f"{sens.gravity_gain:.3f}"
    sc = ident.scores["train"]
    comments = {
        "estimator.brake_balance_front": f"[-] truth torques while braking, {sp.brake.rows} rows",
        "estimator.drive_share_front": f"[-] truth torques under drive, {sp.drive.rows} rows",
        "estimator.rolling_resistance_arm": (
            f"[m] f_rr R: axles' left / right torque on load difference, {sp.rolling.rows} rows, "
            f"RMS {sp.rolling.rms:.1f} N m"
            if sp.rolling.rows
            else "[m] no load difference in the runs: no rolling resistance"
        ),
        "estimator.abs_age": (
            f"[s] fitted: ABS minus truth wheel speed on ax / R, {sens.abs_age_rows} rows"
            if sens.abs_age is not None
            else "[s] default (no measured wheel speeds to fit it)"
        ),
        "estimator.imu_gravity": f"fitted gain of g sin(roll/pitch) in the IMU: {gk}",
        "estimator.suspension": (
            f"roll, pitch filters: grid + least squares; RMS roll {s.roll.rms:.2e} rad, "
            f"pitch {s.pitch.rms:.2e} rad; heave filter: the grid node of the best load fit"
        ),
        "estimator.loads": (
            f"load model, 11 coefficients per wheel: least squares; RMS {sc['fz_rms']:.1f} N, "
            f"max {sc['fz_max']:.0f} N"
        ),
        "estimator.tire": (
            f"tire model: bounded least squares; RMS Fx {ident.tire.rms_fx:.0f} N, "
            f"Fy {ident.tire.rms_fy:.0f} N"
        ),
        "estimator.noise": "not identified: the tuned defaults of ecu/observer/ekf_params.py",
        "estimator.learning": "not identified: the defaults of ecu/observer/ekf_params.py",
    }
    return table, comments


def section_text(ident: Identification, source: str, header: list[str]) -> str:
    """The TOML text of the section; ``header`` lines go right below ``[estimator]`` (inside
    the section, so that a later ``replace_section`` replaces them too)."""
    table, comments = estimator_section(ident, source)
    return with_header(format_section("estimator", table, comments), header)


def with_header(section: str, header: list[str]) -> str:
    """``section`` with ``header`` as comment lines right below its first line."""
    lines = section.split("\n")
    return "\n".join([lines[0], *(f"# {h}" for h in header), *lines[1:]]) + "\n"
