"""The drive calibration written out: a complete vehicle file, its JSON and a summary.

``vehicle_text(cal, command)`` is the TOML the ECU loads (``[vehicle]``, ``[wheels]``,
``[tire]``, ``[observer]`` from the sheet and stated defaults, ``[estimator]`` from the fits
and priors), each key commented with its source (drive / sheet / prior), its 1-sigma
uncertainty and a note; the header lists what the drive lacked. It is validated as the ECU
reads it (``ecu.observer.params.params_from_dict``) before anything is written. ``to_json``
holds the same, per parameter, for tools.
"""

from __future__ import annotations

import math
import textwrap
import tomllib

import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.ecu.observer.ekf_params import CAMBER_HEAVE_KEYS, LEARNING, NOISE, TIRE_KEYS, WHEELS
from vecu.ecu.observer.params import params_from_dict
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.calibrate import Calibration, Param
from vecu.tools.identify.drive.checks import Mismatch
from vecu.tools.identify.tomlout import _value, format_section

# Burckhardt dry asphalt (Burckhardt & Reimpell 1993) for the paper and extended modes
BURCKHARDT_DRY = (1.2801, 23.99, 0.52)
OBSERVER_DEFAULTS = {  # the SPEC 4 tuning, as in the shipped files
    "theta": 100.0,
    "integrator": "euler",
    "low_speed": 1.0,
    "slip_speed_min": 1.0,
}


def _f(v: object) -> float:
    return float(v)  # type: ignore[arg-type]


def _fmt_sigma(p: Param) -> str:
    if isinstance(p.value, bool | list | dict | np.ndarray) or not math.isfinite(p.sigma):
        return ""
    return f" +- {p.sigma:.2g}"


def _comment(p: Param) -> str:
    return f"{p.source}{_fmt_sigma(p)}; {p.note}".rstrip("; ")


def _line(key: str, p: Param) -> str:
    return f"{key} = {_value(p.value)}  # {_comment(p)}"


def _tire_keys(g: dict[str, Param]) -> list[str]:
    """The [estimator.tire] keys with a parameter of their own (source, sigma, note)."""
    return [k for k, *_ in TIRE_KEYS if f"estimator.tire.{k}" in g]


def _estimator(cal: Calibration, source: str) -> tuple[dict, dict[str, str]]:
    g = cal.params
    susp_keys = [
        f"{a}_{k}" for a in ("roll", "pitch") for k in ("frequency", "damping", "gradient")
    ]
    tire = dict(g["estimator.tire"].value)  # type: ignore[arg-type]
    own = _tire_keys(g)
    for k in own:
        tire[k] = float(g[f"estimator.tire.{k}"].value)  # type: ignore[arg-type]
    loads = g["estimator.loads"].value
    table: dict = {
        "source": source,
        "brake_balance_front": g["estimator.brake_balance_front"].value,
        "drive_share_front": g["estimator.drive_share_front"].value,
        "abs_age": g["estimator.abs_age"].value,
        "rolling_resistance_arm": g["estimator.rolling_resistance_arm"].value,
        "imu_gravity": g["estimator.imu_gravity"].value,
        "suspension": {k: g[f"estimator.suspension.{k}"].value for k in susp_keys}
        | {"heave_frequency": 10.0, "heave_damping": 0.3},
        "loads": {w: [float(c) for c in loads[k]] for k, w in enumerate(WHEELS)},  # type: ignore[index]
        "tire": {k: float(tire[k]) for k, *_ in TIRE_KEYS}
        | {k: default for k, *_, default in CAMBER_HEAVE_KEYS},
        "noise": {k: default for k, default, *_ in NOISE},
        "learning": {k: default for k, default, *_ in LEARNING},
    }
    comments = {
        f"estimator.{k}": _comment(g[f"estimator.{k}"])
        for k in (
            "brake_balance_front",
            "drive_share_front",
            "abs_age",
            "rolling_resistance_arm",
            "imu_gravity",
        )
    }
    comments |= {
        f"estimator.suspension.{k}": _comment(g[f"estimator.suspension.{k}"]) for k in susp_keys
    }
    comments["estimator.suspension.heave_frequency"] = "prior: the schema's default [rad/s]"
    comments["estimator.suspension.heave_damping"] = "prior: the schema's default [-]"
    comments["estimator.loads"] = _comment(g["estimator.loads"])
    comments["estimator.tire"] = _comment(g["estimator.tire"])
    for k in own:
        comments[f"estimator.tire.{k}"] = _comment(g[f"estimator.tire.{k}"])
    for k, *_ in CAMBER_HEAVE_KEYS:  # an axle's two forces cancel in ay: no sensor sees them
        comments[f"estimator.tire.{k}"] = (
            "prior: 0, not observable from a drive (the camber of the axle's travel gives its "
            "wheels equal and opposite forces); a K&C camber gain could give it"
        )
    comments["estimator.noise"] = "not identified: the tuned defaults of ecu/observer/ekf_params.py"
    comments["estimator.learning"] = "not identified: the defaults of ecu/observer/ekf_params.py"
    return table, comments


def vehicle_text(cal: Calibration, command: str, mismatches: list[Mismatch]) -> str:
    """The whole vehicle file (module docstring); ``UserError`` if it would not load."""
    s, g = cal.sheet, cal.params
    head = [
        f"Vehicle file of {s.name}, written by `{command}` (tools/identify/drive) from "
        f"{', '.join(cal.drives)} ({cal.seconds:.0f} s moving) and the data sheet {s.path}. "
        "Every key says where it came from: drive (fitted on the log, with its 1-sigma "
        "uncertainty), sheet (the data sheet) or prior (a stated physical prior). Every fit: "
        "the JSON beside this file.",
    ]
    lines = [f"# {w}" for h in head for w in textwrap.wrap(h, 94)]
    if cal.lacks:
        lines.append("# What the drive lacked:")
        lines += [f"#   - {w}" for x in cal.lacks for w in textwrap.wrap(x, 90)]
    for m in mismatches:
        lines += [f"# MISMATCH {w}" for w in textwrap.wrap(f"{m.what}: {m.text}", 88)]
    lines += [
        f"name = {_value(s.name)}",
        f"source = {_value('vecu identify --drive: ' + command)}",
        "",
        "[vehicle]",
    ]
    for key in (
        "mass",
        "izz",
        "lf",
        "lr",
        "half_track_front",
        "half_track_rear",
        "cg_height",
        "steering_ratio",
        "drag_area",
    ):
        lines.append(_line(key, g[f"vehicle.{key}"]))
    lines += [
        "rear_toe_in = 0.0  # prior [rad]",
        "rolling_resistance = 0.0  # prior [-] (the estimator's rolling_resistance_arm carries it)",
        "",
        "[wheels]",
    ]
    lines += [
        _line("inertia", g["wheels.inertia"]),
        _line("rolling_radius", g["wheels.rolling_radius"]),
    ]
    c1, c2, c3 = BURCKHARDT_DRY
    lines += [
        "",
        "[tire]  # paper and extended modes: Burckhardt dry asphalt (prior)",
        f"c1 = {c1}",
        f"c2 = {c2}",
        f"c3 = {c3}",
        "sigma_x = 0.1  # prior [m]",
        "sigma_y = 0.1  # prior [m]",
        "",
        "[observer]  # the SPEC 4 tuning (defaults)",
    ]
    for k, v in OBSERVER_DEFAULTS.items():
        lines.append(f"{k} = {_value(v)}")
    roll, pitch = g["estimator.suspension.roll_gradient"], g["estimator.suspension.pitch_gradient"]
    lines += [
        f"load_height = {_value(s.cg_height)}  # sheet [m] extended mode: lateral transfer height",
        f"roll_share_front = {priors.ROLL_SHARE_FRONT}  # prior [-] extended mode",
        f"roll_gradient = {_value(max(_f(roll.value), 0.0))}  # {roll.source} [rad per m/s^2]",
        f"pitch_gradient = {_value(max(_f(pitch.value), 0.0))}  # {pitch.source} [rad per m/s^2]",
        "",
    ]
    table, comments = _estimator(cal, f"vecu identify --drive ({', '.join(cal.drives)})")
    text = "\n".join(lines) + "\n" + format_section("estimator", table, comments) + "\n"
    try:
        params_from_dict(read_toml(text), "the drive-calibrated file")
    except (ConfigError, tomllib.TOMLDecodeError) as exc:
        raise UserError(
            f"the calibrated parameters do not pass the parameter check: {exc}"
        ) from None
    return text


def _plain(v: object) -> object:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.floating | np.integer):
        return v.item()
    return v


def to_json(cal: Calibration, meta: dict, mismatches: list[Mismatch]) -> dict:
    """Every parameter with source, sigma and note; what the drive lacked; the mismatches."""
    return {
        **meta,
        "drives": cal.drives,
        "moving_seconds": cal.seconds,
        "parameters": {
            k: {
                "value": _plain(p.value),
                "source": p.source,
                "sigma": p.sigma if math.isfinite(p.sigma) else None,
                "note": p.note,
            }
            for k, p in cal.params.items()
        },
        "lacks": cal.lacks,
        "mismatches": [{"what": m.what, "text": m.text} for m in mismatches],
    }


def summary_lines(cal: Calibration) -> list[str]:
    """A short stdout summary: the drive-fitted values, then the counts per source."""
    out = [f"{'parameter':40s} {'value':>12s} {'sigma':>10s}  source"]
    for k, p in cal.params.items():
        if isinstance(p.value, dict | np.ndarray):
            continue
        if isinstance(p.value, list):
            val = "[" + ", ".join(f"{x:.4f}" for x in p.value) + "]"
            out.append(f"{k:40s} {val}  {p.source}")
            continue
        val = str(p.value) if isinstance(p.value, bool) else f"{float(p.value):.5g}"  # type: ignore[arg-type]
        sig = f"{p.sigma:.2g}" if math.isfinite(p.sigma) else "-"
        out.append(f"{k:40s} {val:>12s} {sig:>10s}  {p.source}")
    n = {
        src: sum(p.source == src for p in cal.params.values())
        for src in ("drive", "sheet", "prior")
    }
    out.append(f"from the drive {n['drive']}, the sheet {n['sheet']}, priors {n['prior']}")
    out += [f"lacks: {x}" for x in cal.lacks]
    return out
