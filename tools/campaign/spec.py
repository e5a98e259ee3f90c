"""A campaign spec (TOML) and the runs it stands for: one ``Cell`` per run, each with its id.

A spec (``tools/campaign/examples/demo.toml`` has every key, commented):

    name = "demo"                       # the results folder's default name
    duration = 2.0                      # [s] optional cap on every scenario
    [sweep]                             # the product of these lists, one run each
    scenarios = ["paper_braking_in_turn", "step_steer"]   # names or .toml files
    vehicles = [2]                      # CommonRoad sets; omitted: each scenario's own
    models = ["twotrack"]               # mb | twotrack | mb_cr         (default ["mb"])
    modes = ["ekf", "paper"]            # auto | ekf | paper | extended (default ["auto"])
    sensors = ["realistic"]             # presets, sensor .toml files or catalogue:NAME[@ONSET]
    seeds = [0, 1, 2]                   # or {start = 0, count = 3}
    faults = ["", "seed=1; drop=0.01"]  # "" = none; specs or TOML files (vecu run --faults)
    params = ["cr_vehicle2"]            # optional observer parameter sets
    [spread]                            # Monte Carlo: `samples` cars per sweep cell
    samples = 8
    seed = 1                            # the draws' seed (draw i is the same car everywhere)
    mass = 0.10                         # uniform +-10 % (a factor 0.9 .. 1.1)
    cg_height = {normal = 0.05}         # a factor 1 + N(0, 0.05), clipped to +-3 sigma
    friction = 0.1
    tire_stiffness = 0.1
    gyro_offset = 0.3                   # [deg/s] uniform +-0.3 (offsets: absolute)
    [fleet]                             # replay every log of a folder or glob, one mapping
    logs = "fleet/*.log"                # relative to the spec's folder
    dbc = "mycar.dbc"                   # with mapping: another car's logs
    mapping = "mycar.toml"
    mode = "auto"                       # omitted: vecu replay's choice (the log's or mapping's)

A run is fully described by its ``Cell`` (plain data, what a worker receives); ``run_id`` is
a hash of it, so a resumed campaign knows what is done, and the same spec gives the same
runs and the same drawn numbers on any machine. ``auto`` is resolved here to the mode that
runs, so each row names it. Drawn values are rounded to 6 decimals: the ``--vary`` line of a
row reads back to the very floats the campaign used.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import glob
import hashlib
import itertools
import json
import math
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.ecu.observer import MODE_NAMES
from vecu.plant import scenarios
from vecu.plant.sensors.config import PRESETS
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text
from vecu.tools.cli.modes import CHOICES as MODE_CHOICES
from vecu.tools.cli.modes import resolve_mode
from vecu.tools.cli.plantopts import CATALOGUE, MODELS, load_scenario, sensor_config
from vecu.tools.cli.vary import KEYS as VARY_KEYS
from vecu.tools.cli.vary import OFFSETS, format_vary, make_vary
from vecu.tools.rig.embedded import observer_params_for

TOP_KEYS = ("name", "description", "duration", "sweep", "spread", "fleet")
SWEEP_KEYS = ("scenarios", "vehicles", "models", "modes", "sensors", "seeds", "faults", "params")
FLEET_KEYS = ("logs", "dbc", "mapping", "params", "mode")
MAX_RUNS = 100_000  # runs of one spec: counted before any is built (more: split it)


@dataclass(frozen=True)
class Cell:
    """One run of a campaign (a sweep run, or with ``kind="replay"`` one log of a fleet)."""

    kind: str = "run"  # "run" | "replay"
    scenario: str = ""  # shipped name or absolute path of a scenario file
    vehicle: int = 0  # CommonRoad set (0: the scenario's own)
    model: str = "mb"
    mode: str = "ekf"  # the mode that runs (auto resolved; replay: "" = vecu replay's own)
    sensors: str = "realistic"
    seed: int = 0
    faults: str = ""
    params: str = ""  # "" = the vehicle's default set
    duration: float = 0.0  # [s] 0 = the scenario's
    sample: int = -1  # Monte Carlo draw (-1: nominal car)
    vary: str = ""  # the draw as a --vary spec
    log: str = ""  # replay: the log's absolute path
    dbc: str = ""
    mapping: str = ""

    @cached_property
    def run_id(self) -> str:
        # the fields are plain values: this is asdict(self), without its deep copies
        doc = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def inputs(self) -> dict[str, Any]:
        return {"run_id": self.run_id, **asdict(self)}


@dataclass(frozen=True)
class Spec:
    name: str
    path: Path
    cells: tuple[Cell, ...]


def _err(path: Path, msg: str) -> ConfigError:
    return ConfigError(f"{path}: {msg}")


def _check_keys(path: Path, where: str, table: dict, allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise _err(path, f"unknown key {where}{k!r}; valid: {', '.join(allowed)}")


def _strings(path: Path, key: str, v: Any) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
        raise _err(path, f"sweep.{key} must be a non-empty list of strings")
    return v


def _ints(path: Path, key: str, v: Any, lo: int, hi: int) -> list[int]:
    if isinstance(v, dict):
        _check_keys(path, f"sweep.{key}.", v, ("start", "count"))
        start, count = v.get("start", 0), v.get("count", 1)
        if not isinstance(start, int) or not isinstance(count, int) or count < 1:
            raise _err(path, f"sweep.{key} = {{start, count}} needs integers, count >= 1")
        v = list(range(start, start + count))
    if isinstance(v, int) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, list) or not v or not all(type(x) is int for x in v):
        raise _err(path, f"sweep.{key} must be a non-empty list of integers")
    for x in v:
        if not lo <= x <= hi:
            raise _err(path, f"sweep.{key} value {x} is outside {lo} .. {hi}")
    return v


def _file_or_name(base: Path, value: str, names: tuple[str, ...] | list[str]) -> str:
    """A shipped name as it is; a file (``.toml`` or with a ``/``) made absolute against the
    spec's folder; anything else stays a name (its loader names the valid ones)."""
    if value in names or not value or not (value.endswith(".toml") or "/" in value):
        return value
    return str((base / value).resolve())


def _checked_sensors(path: Path, value: str) -> str:
    """A ``catalogue:NAME[@ONSET]`` sensor spec, a preset or a sensor file, kept as it is once
    loaded here (a worker and the row's ``vecu run`` line resolve it with
    ``tools.cli.plantopts.sensor_config``): a bad one fails the spec, not each of its runs."""
    try:
        sensor_config(value, "sweep.sensors")
    except (UserError, ConfigError) as exc:
        raise _err(
            path, str(exc) if value.startswith(CATALOGUE) else f"sweep.sensors: {exc}"
        ) from None
    return value


def _size(v: Any) -> int:
    """How many values a sweep entry stands for, without building them (a malformed entry
    counts 1: its own check names it)."""
    if isinstance(v, list):
        return max(len(v), 1)
    if isinstance(v, dict):
        count = v.get("count", 1)
        return count if type(count) is int and count > 0 else 1
    return 1


def sweep_size(doc: dict) -> tuple[int, str]:
    """The number of runs the spec's [sweep] and [spread] describe (the product of the
    sizes, nothing built), and that product written out (``"2 x 3 x 4"``)."""
    sw = doc.get("sweep")
    if not isinstance(sw, dict):
        return 0, ""
    sizes = [_size(sw[k]) for k in SWEEP_KEYS if k in sw]
    spread = doc.get("spread")
    if isinstance(spread, dict):
        sizes.append(_size({"count": spread.get("samples", 1)}))
    return math.prod(sizes), " x ".join(str(n) for n in sizes if n > 1) or "1"


def _check_size(path: Path, doc: dict) -> None:
    """More than ``MAX_RUNS`` runs is refused before any is built (one sentence, the count)."""
    n, product = sweep_size(doc)
    if n > MAX_RUNS:
        raise _err(
            path,
            f"the sweep describes {n:,} runs ({product}), more than the {MAX_RUNS:,} a "
            "campaign may hold; split it into several specs",
        )


def _sweep_cells(path: Path, doc: dict, duration: float) -> list[Cell]:
    sw = doc.get("sweep", {})
    if not isinstance(sw, dict):
        raise _err(path, "[sweep] must be a table")
    _check_keys(path, "sweep.", sw, SWEEP_KEYS)
    _check_size(path, doc)
    base = path.parent
    names = scenarios.names()
    scen = [_file_or_name(base, s, names) for s in _strings(path, "scenarios", sw.get("scenarios"))]
    loaded = {s: load_scenario(s) for s in scen}  # every file is checked before a run starts
    vehicles = _ints(path, "vehicles", sw["vehicles"], 1, 3) if "vehicles" in sw else [0]
    models = _strings(path, "models", sw.get("models", ["mb"]))
    modes = _strings(path, "modes", sw.get("modes", ["auto"]))
    sensors = [
        _checked_sensors(path, s)
        if s.startswith(CATALOGUE)
        else _file_or_name(base, s, tuple(PRESETS))
        for s in _strings(path, "sensors", sw.get("sensors", ["realistic"]))
    ]
    for s in sensors:  # every sensor file is checked here, not in each run that uses it
        if not s.startswith(CATALOGUE):
            _checked_sensors(path, s)
    seeds = _ints(path, "seeds", sw.get("seeds", [0]), 0, 2**32 - 1)
    faults = sw.get("faults", [""])
    faults = _strings(path, "faults", faults if faults else [""])
    faults = [f if ("=" in f or not f) else _file_or_name(base, f, ()) for f in faults]
    params = [
        _file_or_name(base, p, ()) if p.endswith(".toml") else p
        for p in _strings(path, "params", sw.get("params", [""]))
    ]
    for m in models:
        if m not in MODELS:
            raise _err(path, f"sweep.models: {m!r} is not one of {', '.join(MODELS)}")
    for m in modes:
        if m not in MODE_CHOICES:
            raise _err(path, f"sweep.modes: {m!r} is not one of {', '.join(MODE_CHOICES)}")
    draws = _draws(path, doc.get("spread"))
    cells = []
    resolved_of: dict[tuple[str, str, int], int] = {}  # (mode, params, vehicle) -> mode
    for s, v, mdl, mode, sens, seed, flt, prm in itertools.product(
        scen, vehicles, models, modes, sensors, seeds, faults, params
    ):
        veh = v or loaded[s].vehicle
        key = (mode, prm, veh)
        if key not in resolved_of:
            resolved_of[key] = resolve_mode(mode, prm or observer_params_for(veh))
        resolved = resolved_of[key]
        base_cell = Cell(scenario=s, vehicle=v, model=mdl, mode=MODE_NAMES[resolved],
                         sensors=sens, seed=seed, faults=flt, params=prm,
                         duration=duration)  # fmt: skip
        for i, values in draws:
            vary = format_vary(values) if values else ""
            cells.append(_replace(base_cell, sample=i, vary=vary))
    return cells


def _replace(c: Cell, **kw: Any) -> Cell:
    return dataclasses.replace(c, **kw)


def _draws(path: Path, spread: Any) -> list[tuple[int, dict[str, float]]]:
    """``[(i, {key: value})]``: the nominal car alone, or ``samples`` drawn cars."""
    if spread is None:
        return [(-1, {})]
    if not isinstance(spread, dict):
        raise _err(path, "[spread] must be a table")
    _check_keys(path, "spread.", spread, ("samples", "seed", *VARY_KEYS))
    n, seed = spread.get("samples", 1), spread.get("seed", 0)
    if type(n) is not int or not 1 <= n <= 100_000 or type(seed) is not int or seed < 0:
        raise _err(path, "spread.samples (1 .. 100000) and spread.seed (>= 0) must be integers")
    laws: dict[str, tuple[str, float]] = {}
    for k in VARY_KEYS:
        if k not in spread:
            continue
        v = spread[k]
        law = "uniform"
        if isinstance(v, dict):
            if len(v) != 1 or next(iter(v)) not in ("uniform", "normal"):
                raise _err(path, f"spread.{k} must be a number or {{uniform = X}} / {{normal = X}}")
            law, v = next(iter(v.items()))
        if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
            raise _err(path, f"spread.{k} must be a finite number >= 0")
        laws[k] = (law, float(v))
    out = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])  # draw i depends on nothing else
        values = {}
        for k, (law, w) in laws.items():
            u = rng.uniform(-1.0, 1.0) if law == "uniform" else np.clip(rng.normal(), -3, 3)
            x = float(u) * w + (0.0 if k in OFFSETS else 1.0)
            values[k] = round(x, 6)
        make_vary(values, f"{path}: [spread]")  # in range, or one sentence now
        out.append((i, values))
    return out


def _fleet_cells(path: Path, doc: dict) -> list[Cell]:
    fl = doc.get("fleet")
    if fl is None:
        return []
    if not isinstance(fl, dict) or "logs" not in fl:
        raise _err(path, "[fleet] must be a table with logs = FOLDER or GLOB")
    _check_keys(path, "fleet.", fl, FLEET_KEYS)
    pattern = str(path.parent / fl["logs"])
    if Path(pattern).is_dir():
        pattern = str(Path(pattern) / "*")
    logs = sorted(p for p in glob.glob(pattern) if Path(p).is_file())
    if not logs:
        raise _err(path, f"fleet.logs: no log matches {fl['logs']!r}")
    base = path.parent
    mode = fl.get("mode", "")  # "": as vecu replay picks (the recorded one, the mapping's)
    if mode and mode not in MODE_CHOICES:
        raise _err(path, f"fleet.mode: {mode!r} is not one of {', '.join(MODE_CHOICES)}")
    return [
        Cell(kind="replay", log=str(Path(p).resolve()), mode=mode, model="",
             sensors="", dbc=_file_or_name(base, fl.get("dbc", ""), ()),
             mapping=_file_or_name(base, fl.get("mapping", ""), ()),
             params=str(fl.get("params", "")))
        for p in logs
    ]  # fmt: skip


@contextlib.contextmanager
def _no_gc():
    """The cyclic GC paused while the cells are built: they hold no cycles, and its passes
    over 10^5 new objects cost 6x the building (14 s instead of 2 s)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def load_spec(spec_path: str | Path) -> Spec:
    """Read and check a campaign spec; every run it describes, in a stable order."""
    import tomllib

    path = Path(spec_path).resolve()
    try:
        doc = read_toml(read_text(spec_path, "SPEC"))
    except tomllib.TOMLDecodeError as exc:
        raise _err(path, f"not valid TOML ({exc})") from None
    _check_keys(path, "", doc, TOP_KEYS)
    duration = doc.get("duration", 0.0)
    if not isinstance(duration, int | float) or not math.isfinite(duration) or duration < 0:
        raise _err(path, "duration must be a number of seconds > 0")
    with _no_gc():
        cells = _sweep_cells(path, doc, float(duration)) if "sweep" in doc else []
    cells += _fleet_cells(path, doc)
    if not cells:
        raise _err(path, "a campaign needs a [sweep] with scenarios or a [fleet] with logs")
    if len(cells) > MAX_RUNS:
        raise _err(path, f"{len(cells)} runs is more than {MAX_RUNS}; split the campaign")
    ids = [c.run_id for c in cells]
    if len(set(ids)) != len(ids):
        raise _err(path, "two runs of the sweep are the same (a value is listed twice)")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name:
        raise _err(path, "name must be a non-empty string without '/'")
    return Spec(name=name, path=path, cells=tuple(cells))
