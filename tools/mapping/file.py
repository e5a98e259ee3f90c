"""The mapping file read and checked: which signals of another car's DBC feed each observer
input, and how (each entry checked against the DBC by ``tools.mapping.entry``).

A mapping is TOML (shipped ones in ``tools/mapping/cars/``)::

    name = "subaru_motec"
    params = "subaru_motec"      # vehicle parameter file: a shipped name or a path (relative
                                 # to the mapping file); optional when --params is given
    mode = "paper"               # optional: auto | paper | extended | ekf (default auto)
    timeout_cycles = 3           # optional: the ECU's G_TIMEOUT_CYCLES (input timeout)
    channel = "can0"             # optional: read only this channel (bus) of the log

    [inputs]                     # all eight
    ws_fl = { message = "ID_D4", signal = "WS_FL", unit = "m/s" }
    ...
    swa   = { message = "STEER", signals = ["ANGLE", "FRACTION"], unit = "deg", sign = -1 }

    [reference]                  # optional: signals copied to the estimates table (ref_<name>)
    speed = { message = "ID_D1", signal = "SPEED", unit = "km/h" }   # written in m/s

Keys of an entry: ``message`` (name, or frame ID as an integer), ``signal`` or ``signals``
(a list: their sum is used, e.g. a coarse and a fine part of one angle), ``unit``,
``scale``, ``offset``, ``sign``, ``channel`` (overrides the mapping's), ``ignore_dbc_unit``.
Sums only: there is no expression language (no eval). The value given to the observer is

    value = sign * unit_factor * (scale * (x_1 + ... + x_n) + offset)   x: the DBC's values

with unit_factor converting ``unit`` to the input's SI unit (``units.UNITS``); a linear wheel
speed (m/s, km/h, mph) is divided by that wheel's rolling radius from the parameter file.
The unit is checked against the DBC's own: when the DBC gives a unit ``units`` knows, a
mapping that omits ``unit`` gets the DBC's, and one that declares another is an error (set
``ignore_dbc_unit = true`` where the DBC is known to be wrong). References are converted to
SI the same way when their unit is known (else copied as they are).

Inputs: ``ws_fl ws_fr ws_rl ws_rr`` wheel speeds, ``ax ay`` accelerations (ISO 8855: x
forward, y left), ``yaw_rate`` (positive left), and either ``swa`` (steering-wheel angle,
positive left) or ``road_wheel_angle`` (front road-wheel angle, multiplied by the vehicle's
steering ratio). Every mistake (an unknown key, a missing input, a unit that contradicts the
DBC, a message or signal the DBC lacks, a broken message) is a ``ConfigError`` of one
sentence; unknown keys name the nearest valid one.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.ecu.observer import load_params
from vecu.ecu.observer.params import VehicleParams
from vecu.tools.cli.fileio import read_text, spec_file
from vecu.tools.mapping.entry import (
    DIMENSIONS,
    WHEEL_INPUTS,
    EntryReader,
    Source,
    channel_name,
    unknown_key,
)

MAPPINGS_DIR = Path(__file__).resolve().parent / "cars"
INPUTS = (*WHEEL_INPUTS, "ax", "ay", "yaw_rate", "swa")
TOP_KEYS = ("name", "description", "params", "mode", "timeout_cycles", "channel", "inputs",
            "reference")  # fmt: skip


@dataclass
class Mapping:
    name: str
    path: Path
    params: VehicleParams
    params_ref: str
    mode: str
    timeout_cycles: float | None
    inputs: dict[str, Source]  # keys INPUTS ("swa" also when given as road_wheel_angle)
    reference: dict[str, Source] = field(default_factory=dict)
    channel: str | None = None
    keys: dict[str, str] = field(default_factory=dict)  # input -> key in the file

    def messages(self) -> set[str]:
        return {s.message for s in (*self.inputs.values(), *self.reference.values())}


def resolve_mapping_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    path = Path(text) if (text.endswith(".toml") or "/" in text) else MAPPINGS_DIR / f"{text}.toml"
    if not path.is_file():
        shipped = ", ".join(sorted(p.stem for p in MAPPINGS_DIR.glob("*.toml")))
        raise ConfigError(f"mapping file {path} does not exist; give a path or one of: {shipped}")
    return path


def entry_lines(text: str) -> dict[tuple[str, str], int]:
    """(table, key) -> line number of each ``key = ...`` or ``[table.key]`` in a TOML text."""
    out: dict[tuple[str, str], int] = {}
    section = ""
    for no, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if m := re.match(r"^\[\s*([A-Za-z0-9_.]+)\s*\]", s):
            section = m.group(1)
            if "." in section:
                head, key = section.split(".", 1)
                out.setdefault((head, key), no)
            continue
        if m := re.match(r"^([A-Za-z0-9_]+)\s*=", s):
            out.setdefault((section, m.group(1)), no)
    return out


def load_mapping(name_or_path: str | Path, db, params: str | Path | None = None) -> Mapping:
    """Read and check a mapping against the car's cantools database ``db``.

    ``params`` (the command line's --params) overrides the mapping's own parameter file.
    """
    path = resolve_mapping_path(name_or_path)
    text = read_text(path, "--mapping")  # a binary or non-UTF-8 file: one sentence
    try:
        doc = read_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"mapping {path} is not valid TOML ({exc})") from None
    where = f"mapping {path.name}"
    for key in doc:
        if key not in TOP_KEYS:
            raise unknown_key(where, "the mapping's top level", key, TOP_KEYS)
    params_ref = params if params is not None else doc.get("params")
    if params_ref is None:
        raise ConfigError(f'{where} needs params = "<vehicle parameter file>" (or give --params)')
    if not isinstance(params_ref, str | Path):
        raise ConfigError(f"{where}: params must be a file name or path, got {params_ref!r}")
    params_ref = str(params_ref)
    if params is None and (params_ref.endswith(".toml") or "/" in params_ref):
        p = Path(params_ref)
        params_ref = str(p if p.is_absolute() else path.parent / p)
    if Path(params_ref).is_file():  # a binary or non-UTF-8 file: one sentence
        spec_file(params_ref, "--params" if params is not None else f"{where}: params")
    vehicle = load_params(params_ref)
    mode = doc.get("mode", "auto")
    if mode not in ("auto", "paper", "extended", "ekf"):
        raise ConfigError(f"{where}: mode must be auto, paper, extended or ekf, got {mode!r}")
    timeout = doc.get("timeout_cycles")
    if timeout is not None and (
        isinstance(timeout, bool) or not isinstance(timeout, int) or not 1 <= timeout <= 100
    ):
        raise ConfigError(f"{where}: timeout_cycles must be an integer in 1..100, got {timeout!r}")
    channel = channel_name(where, "channel", doc.get("channel"))
    table = doc.get("inputs")
    if not isinstance(table, dict):
        raise ConfigError(f"{where} has no [inputs] table; it must map {', '.join(INPUTS)}")
    given = dict(table)
    if "road_wheel_angle" in given and "swa" in given:
        raise ConfigError(f"{where}: give either inputs.swa or inputs.road_wheel_angle, not both")
    for key in given:
        if key not in DIMENSIONS:
            near = difflib.get_close_matches(key, list(DIMENSIONS), n=1, cutoff=0.5)
            hint = (
                f"did you mean {near[0]!r}?" if near else f"the inputs are {', '.join(DIMENSIONS)}"
            )
            raise ConfigError(f"{where}: unknown input {key!r}; {hint}")
    lines = entry_lines(text)
    ctx = EntryReader(where, db, vehicle, channel, lines)
    inputs: dict[str, Source] = {}
    keys: dict[str, str] = {}
    for name in INPUTS:
        key = "road_wheel_angle" if name == "swa" and "road_wheel_angle" in given else name
        if key not in given:
            raise ConfigError(f"{where}: input {name!r} is not mapped; add inputs.{name}")
        inputs[name] = ctx.source("inputs", key, given[key], name=name)
        keys[name] = key
    reference = {}
    ref_table = doc.get("reference") or {}
    if not isinstance(ref_table, dict):
        raise ConfigError(f"{where}: reference must be a table ([reference])")
    for name, entry in ref_table.items():
        reference[name] = ctx.source("reference", name, entry, name=name)
    mapping = Mapping(
        name=str(doc.get("name", path.stem)),
        path=path,
        params=vehicle,
        params_ref=params_ref,
        mode=mode,
        timeout_cycles=None if timeout is None else float(timeout),
        inputs=inputs,
        reference=reference,
        channel=channel,
        keys=keys,
    )
    return mapping
