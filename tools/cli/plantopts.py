"""The plant's command-line options, shared by ``vecu run``, ``vecu plant`` and ``vecu hil-check``.

``add_plant_arguments`` adds ``--scenario --model --seed --sensors``; ``load_scenario``,
``sensor_config`` and ``make_simulation`` turn their values into objects, with a
one-sentence ``ConfigError``/``UserError`` for a bad name or file.

A sensor spec is a preset (``realistic``, ``ideal``, ``offsets``), a sensor TOML file, or
``catalogue:NAME`` / ``catalogue:NAME@ONSET``: the realistic preset with the faults of
``plant.sensors.faults.catalogue()[NAME]``, their onset moved to ONSET [s] when given (an
``end`` moves with it).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.plant import scenarios
from vecu.tools.cli import argtypes
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input

if TYPE_CHECKING:  # the sensor models (numba) are imported when a spec is read: --help is light
    from vecu.plant.sensors import SensorConfig

MODELS = ("mb", "twotrack", "mb_cr")
CATALOGUE = "catalogue:"  # prefix of a sensor spec naming a case of the fault catalogue
SENSORS_HELP = (
    "sensor models: realistic (ABS edge timing, IMU noise, bias and gravity; default), ideal "
    "(true values, DBC quantization only), offsets (realistic plus a 0.5 deg/s gyro and a "
    "0.1 m/s^2 ay offset), a sensor TOML file (base realistic, then [abs] [imu] [sas] tables "
    "and [[fault]] tables of sensor faults) or catalogue:NAME[@ONSET] (realistic plus the "
    "fault case NAME of vecu.plant.sensors.faults.catalogue(), e.g. catalogue:gyro_stuck@3.5; "
    "onset 2 s unless given)"
)


def add_plant_arguments(p: argparse.ArgumentParser, repeat_scenario: bool = False) -> None:
    """``--scenario`` (repeatable: ``repeat_scenario``), ``--model``, ``--seed``, ``--sensors``."""
    shipped = ", ".join(scenarios.names())
    if repeat_scenario:
        p.add_argument("--scenario", action="append", metavar="NAME|FILE",
                       help=f"scenario to play, repeatable (default {scenarios.DEFAULT}); "
                       f"shipped: {shipped}, or a scenario .toml file")  # fmt: skip
    else:
        p.add_argument("--scenario", default=scenarios.DEFAULT, metavar="NAME|FILE",
                       help=f"scenario to drive (default {scenarios.DEFAULT}); shipped: "
                       f"{shipped}, or a scenario .toml file")  # fmt: skip
    p.add_argument("--model", choices=MODELS, default="mb",
                   help="plant vehicle model: CommonRoad multi-body, compiled (mb, default), "
                   "the paper's two-track model driven by known torques (twotrack, lighter) "
                   "or the multi-body model through the CommonRoad package itself (mb_cr, "
                   "the reference: the same numbers, about 20x slower)",
                   )  # fmt: skip
    p.add_argument("--seed", type=argtypes.seed, default=0, metavar="N",
                   help=f"sensor models' seed, 0 .. {argtypes.SEED_MAX} (default 0)")  # fmt: skip
    p.add_argument("--sensors", default="realistic",
                   metavar="realistic|ideal|offsets|FILE|catalogue:NAME[@ONSET]",
                   help=SENSORS_HELP)  # fmt: skip


def catalogue_config(spec: str, option: str = "--sensors") -> SensorConfig:
    """``catalogue:NAME[@ONSET]``: the realistic preset plus that case's faults (``UserError``,
    one sentence, for an unknown NAME or a bad ONSET)."""
    from vecu.plant.sensors import SensorConfig
    from vecu.plant.sensors.config import validate
    from vecu.plant.sensors.faults import catalogue

    name, at, onset_text = spec.removeprefix(CATALOGUE).partition("@")
    cases = catalogue()
    if name not in cases:
        raise UserError(
            f"{option}: {name!r} is not a case of the sensor fault catalogue; "
            f"its cases are {', '.join(cases)}"
        )
    faults = cases[name]
    if at:
        try:
            onset = float(onset_text)
        except ValueError:
            onset = math.nan
        if not math.isfinite(onset) or onset < 0:
            raise UserError(
                f"{option}: the onset after '@' in {spec!r} must be a time >= 0 s, "
                f"e.g. {CATALOGUE}{name}@3.5"
            )
        faults = tuple(
            dataclasses.replace(
                f, onset=onset, end=None if f.end is None else f.end - f.onset + onset
            )
            for f in faults
        )
    cfg = dataclasses.replace(SensorConfig.realistic(), faults=faults)
    validate(cfg)
    return cfg


def sensor_config(spec: str, option: str = "--sensors") -> SensorConfig:
    """A preset name, a TOML file or ``catalogue:NAME[@ONSET]`` (``ConfigError`` for a bad
    file, ``UserError`` for a bad name)."""
    from vecu.plant.sensors import load_toml
    from vecu.plant.sensors.config import PRESETS

    if spec in PRESETS:
        return PRESETS[spec]()
    if spec.startswith(CATALOGUE):
        return catalogue_config(spec, option)
    if spec.endswith(".toml") or Path(spec).exists():
        check_input(spec, option)
        return load_toml(spec)
    raise UserError(
        f"{option} must be one of {', '.join(PRESETS)}, a .toml file or {CATALOGUE}NAME, "
        f"got {spec!r}"
    )


def load_scenario(spec: str) -> scenarios.Scenario:
    """A shipped scenario name or a path to a scenario file (``ConfigError`` if bad)."""
    if spec.endswith(".toml") or "/" in spec:
        check_input(spec, "--scenario")
        return scenarios.load_file(spec)
    return scenarios.load(spec)


def make_simulation(scenario: scenarios.Scenario, model: str, seed: int):
    """The plant simulator (``plant.simulator.Simulation``)."""
    from vecu.plant.simulator import Simulation  # the vehicle models compile on first use

    return Simulation(scenario, model=model, seed=seed)
