"""Scenarios as data: one TOML file per scenario in this folder, and their registry.

A scenario file holds (units in brackets; see ``paper_braking_in_turn.toml``):
    name           str     the file's stem
    description    str     one line
    duration       [s]     simulated time, (0, 120]
    initial_speed  [m/s]   straight-line start speed, [3, 60] (the multi-body model cannot
                           simulate standstill; every scenario ends above ~3 m/s)
    vehicle        int     CommonRoad parameter set, 1..3 (``plant/params/vehicle<N>.toml``)
    [[longitudinal]]       segments, each active from its ``t`` [s] until the next one:
        mode = "speed"     PI speed following to ``speed`` [m/s]
        mode = "pedal"     open loop: ``throttle`` [0..1] of the max drive torque and
                           ``brake_force`` [N] on the pedal
    [lateral]              one steering program:
        mode = "curvature" follow the path curvature ``points`` = [[t, kappa 1/m], ...]
                           (piecewise linear), steering wheel held from ``hold_from`` [s]
        mode = "swa"       open-loop steering-wheel angle ``points`` = [[t, deg], ...]
        mode = "sine_with_dwell"  ``start`` [s], ``frequency`` [Hz], ``amplitude`` [deg],
                           ``dwell`` [s] at the second peak, ``direction`` +1 (left first) or -1

``load(name)`` and ``load_file(path)`` validate everything and raise ``common.errors.ConfigError``
with one sentence naming the file and the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml_file

SCENARIO_DIR = Path(__file__).parent
DEFAULT = "paper_braking_in_turn"
LONG_MODES = ("speed", "pedal")
LAT_MODES = ("curvature", "swa", "sine_with_dwell")
VEHICLES = (1, 2, 3)


@dataclass(frozen=True)
class LongitudinalSegment:
    """One longitudinal driver segment, active from ``t`` [s]."""

    t: float  # [s]
    mode: str  # "speed" | "pedal"
    speed: float = 0.0  # [m/s] target (speed mode)
    throttle: float = 0.0  # [-] share of the max drive torque (pedal mode)
    brake_force: float = 0.0  # [N] pedal force (pedal mode)


@dataclass(frozen=True)
class LateralProgram:
    """The steering program (fields used depend on ``mode``)."""

    mode: str  # "curvature" | "swa" | "sine_with_dwell"
    points: tuple[tuple[float, float], ...] = ()  # (t [s], kappa [1/m] or swa [deg])
    hold_from: float = math.inf  # [s] curvature mode: steering wheel held from here
    start: float = 0.0  # [s] sine with dwell
    frequency: float = 0.7  # [Hz]
    amplitude: float = 0.0  # [deg] steering-wheel angle
    dwell: float = 0.5  # [s]
    direction: int = 1  # +1 left first, -1 right first


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    duration: float  # [s]
    initial_speed: float  # [m/s]
    vehicle: int  # CommonRoad parameter set
    longitudinal: tuple[LongitudinalSegment, ...]
    lateral: LateralProgram
    path: Path | None = None


def names() -> list[str]:
    """The names of the shipped scenarios, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def load(name: str) -> Scenario:
    """The shipped scenario ``name``; an unknown name raises ``ConfigError``."""
    valid = names()
    if name not in valid:
        raise ConfigError(f"unknown scenario {name!r}; valid names are: {', '.join(valid)}")
    scenario = load_file(SCENARIO_DIR / f"{name}.toml")
    if scenario.name != name:
        raise ConfigError(
            f"{scenario.path}: field 'name' is {scenario.name!r} "
            f"but must be the file's stem {name!r}"
        )
    return scenario


def load_file(path: str | Path) -> Scenario:
    """Read and validate a scenario file (any path)."""
    path = Path(path)
    try:
        data = read_toml_file(path)  # binary, not UTF-8, too large: a TOMLDecodeError too
    except FileNotFoundError:
        raise ConfigError(f"scenario file {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"{path} is a folder, not a scenario file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read the scenario file {path} ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not a valid TOML file ({exc})") from None
    return _parse(data, path)


# -- validation ------------------------------------------------------------------------------
def _field(table: dict[str, Any], key: str, where: str, path: Path) -> Any:
    if key not in table:
        raise ConfigError(f"{path}: required field '{where}{key}' is missing")
    return table[key]


def _num(
    table: dict[str, Any],
    key: str,
    lo: float,
    hi: float,
    where: str,
    path: Path,
    default: float | None = None,
) -> float:
    v = table.get(key, default) if default is not None else _field(table, key, where, path)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{path}: field '{where}{key}' must be a number")
    if not lo <= v <= hi:
        raise ConfigError(f"{path}: field '{where}{key}' = {v} is outside [{lo}, {hi}]")
    return float(v)


def _str(table: dict[str, Any], key: str, path: Path) -> str:
    v = _field(table, key, "", path)
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{path}: field '{key}' must be a non-empty string")
    return v


def _parse(data: dict[str, Any], path: Path) -> Scenario:
    name = _str(data, "name", path)
    description = _str(data, "description", path)
    duration = _num(data, "duration", 1e-3, 120.0, "", path)
    v0 = _num(data, "initial_speed", 3.0, 60.0, "", path)
    vehicle = _field(data, "vehicle", "", path)
    if vehicle not in VEHICLES or isinstance(vehicle, bool):
        raise ConfigError(f"{path}: field 'vehicle' = {vehicle!r} must be one of 1, 2, 3")
    return Scenario(
        name=name,
        description=description,
        duration=duration,
        initial_speed=v0,
        vehicle=int(vehicle),
        longitudinal=_parse_long(_field(data, "longitudinal", "", path), path),
        lateral=_parse_lat(_field(data, "lateral", "", path), duration, path),
        path=path,
    )


def _parse_long(raw: Any, path: Path) -> tuple[LongitudinalSegment, ...]:
    if not isinstance(raw, list) or not raw or not all(isinstance(s, dict) for s in raw):
        raise ConfigError(f"{path}: field 'longitudinal' must be a non-empty array of tables")
    segments: list[LongitudinalSegment] = []
    for i, seg in enumerate(raw):
        w = f"longitudinal[{i}]."
        t = _num(seg, "t", 0.0, 120.0, w, path)
        if (i == 0 and t != 0.0) or (segments and t <= segments[-1].t):
            raise ConfigError(f"{path}: field '{w}t' must start at 0 and increase")
        mode = seg.get("mode")
        if mode not in LONG_MODES:
            raise ConfigError(f"{path}: field '{w}mode' must be one of {', '.join(LONG_MODES)}")
        if mode == "speed":
            segments.append(
                LongitudinalSegment(t, mode, speed=_num(seg, "speed", 3.0, 60.0, w, path))
            )
        else:
            thr = _num(seg, "throttle", 0.0, 1.0, w, path, default=0.0)
            brk = _num(seg, "brake_force", 0.0, 2000.0, w, path, default=0.0)
            segments.append(LongitudinalSegment(t, mode, throttle=thr, brake_force=brk))
    return tuple(segments)


def _parse_points(lat: dict[str, Any], lo: float, hi: float, path: Path) -> tuple:
    raw = _field(lat, "points", "lateral.", path)
    ok = isinstance(raw, list) and raw and all(isinstance(p, list) and len(p) == 2 for p in raw)
    if not ok:
        raise ConfigError(f"{path}: field 'lateral.points' must be a list of [t, value] pairs")
    pts = []
    for i, (t, v) in enumerate(raw):
        pair = {"t": t, "value": v}
        w = f"lateral.points[{i}]."
        pts.append((_num(pair, "t", 0.0, 120.0, w, path), _num(pair, "value", lo, hi, w, path)))
        if i and pts[-1][0] <= pts[-2][0]:
            raise ConfigError(f"{path}: field 'lateral.points' times must increase")
    return tuple(pts)


def _parse_lat(lat: Any, duration: float, path: Path) -> LateralProgram:
    if not isinstance(lat, dict):
        raise ConfigError(f"{path}: field 'lateral' must be a table")
    mode = lat.get("mode")
    w = "lateral."
    if mode not in LAT_MODES:
        raise ConfigError(f"{path}: field 'lateral.mode' must be one of {', '.join(LAT_MODES)}")
    if mode == "curvature":
        hold = _num(lat, "hold_from", 0.0, 120.0, w, path) if "hold_from" in lat else math.inf
        return LateralProgram(mode, points=_parse_points(lat, -0.2, 0.2, path), hold_from=hold)
    if mode == "swa":
        return LateralProgram(mode, points=_parse_points(lat, -720.0, 720.0, path))
    direction = lat.get("direction", 1)
    if direction not in (1, -1) or isinstance(direction, bool):
        raise ConfigError(f"{path}: field 'lateral.direction' must be 1 or -1")
    return LateralProgram(
        mode,
        start=_num(lat, "start", 0.0, duration, w, path),
        frequency=_num(lat, "frequency", 0.05, 5.0, w, path),
        amplitude=_num(lat, "amplitude", 0.0, 720.0, w, path),
        dwell=_num(lat, "dwell", 0.0, 10.0, w, path, default=0.5),
        direction=int(direction),
    )
