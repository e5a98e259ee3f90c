"""Mapping file: which signals of another car's DBC feed each observer input, and how.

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
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.ecu.observer import load_params
from vecu.ecu.observer.params import VehicleParams
from vecu.tools.cli.fileio import read_text, spec_file
from vecu.tools.mapping import units
from vecu.tools.mapping.dbcload import check_used

MAPPINGS_DIR = Path(__file__).resolve().parent / "cars"
WHEEL_INPUTS = ("ws_fl", "ws_fr", "ws_rl", "ws_rr")
INPUTS = (*WHEEL_INPUTS, "ax", "ay", "yaw_rate", "swa")
TOP_KEYS = ("name", "description", "params", "mode", "timeout_cycles", "channel", "inputs",
            "reference")  # fmt: skip
ENTRY_KEYS = ("message", "signal", "signals", "unit", "scale", "offset", "sign", "channel",
              "ignore_dbc_unit")  # fmt: skip
# input -> dimensions its unit may have (units.UNITS)
DIMENSIONS: dict[str, tuple[str, ...]] = {
    **{w: ("speed", "angular_speed") for w in WHEEL_INPUTS},
    "ax": ("acceleration",),
    "ay": ("acceleration",),
    "yaw_rate": ("angular_speed",),
    "swa": ("angle",),
    "road_wheel_angle": ("angle",),
}
G0 = units.G0


@dataclass(frozen=True)
class Source:
    """One mapped entry: where it comes from and the linear map onto the wanted unit."""

    name: str  # observer input (or reference) name
    message: str
    frame_id: int
    extended: bool
    signals: tuple[str, ...]  # summed
    channel: str | None  # None: any channel
    factor: float  # sign * unit factor * scale
    bias: float  # sign * unit factor * offset
    unit: str = ""  # the unit converted from ("" unknown)
    si_unit: str = ""  # the unit of the converted value
    line: int = 0  # line of the entry in the mapping file (0 unknown)
    sign: float = 1.0  # the entry's sign (for advice on flipping it)
    scale: float = 1.0  # the entry's scale

    @property
    def signal(self) -> str:
        return "+".join(self.signals)

    def convert(self, x: float) -> float:
        return self.factor * x + self.bias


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


def unknown_key(where: str, what: str, key: str, allowed) -> ConfigError:
    near = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.5)
    hint = f"did you mean {near[0]!r}?" if near else f"expected one of {', '.join(allowed)}"
    return ConfigError(f"{where}: unknown key {key!r} in {what}; {hint}")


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


def _channel(where: str, key: str, v: Any) -> str | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, str | int):
        raise ConfigError(f'{where}: {key} must be a channel name such as "can0", got {v!r}')
    return str(v)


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
    channel = _channel(where, "channel", doc.get("channel"))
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
    ctx = _Ctx(where, db, vehicle, channel, lines)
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


def _number(where: str, key: str, entry: dict, field_: str, default: float) -> float:
    v = entry.get(field_, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{where}: {key}.{field_} must be a number, got {v!r}")
    return float(v)


@dataclass
class _Ctx:
    where: str
    db: Any
    params: VehicleParams
    channel: str | None
    lines: dict[tuple[str, str], int]

    def message(self, key: str, ref: Any):
        if isinstance(ref, int) and not isinstance(ref, bool):
            try:
                return self.db.get_message_by_frame_id(ref)
            except KeyError:
                raise ConfigError(
                    f"{self.where}: {key} names frame ID 0x{ref:X}, which the DBC lacks"
                ) from None
        if not isinstance(ref, str):
            raise ConfigError(f'{self.where}: {key} needs message = "<name in the DBC>"')
        try:
            return self.db.get_message_by_name(ref)
        except KeyError:
            names = [m.name for m in self.db.messages]
            near = difflib.get_close_matches(ref, names, n=1)
            hint = f"did you mean {near[0]!r}?" if near else f"it has: {', '.join(names)}"
            raise ConfigError(
                f"{self.where}: {key} names message {ref!r}, which the DBC lacks; {hint}"
            ) from None

    def signals(self, key: str, entry: dict, msg) -> tuple:
        if ("signal" in entry) == ("signals" in entry):
            raise ConfigError(
                f'{self.where}: {key} needs signal = "..." or signals = ["...", ...] (one of them)'
            )
        names = entry.get("signals", [entry.get("signal")])
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            raise ConfigError(f"{self.where}: {key}.signals must be a list of signal names")
        out = []
        for n in names:
            try:
                sig = msg.get_signal_by_name(n)
            except KeyError:
                have = [s.name for s in msg.signals]
                near = difflib.get_close_matches(n, have, n=1)
                hint = f"did you mean {near[0]!r}?" if near else f"it has: {', '.join(have)}"
                raise ConfigError(
                    f"{self.where}: {key} names signal {n!r}, which message {msg.name} lacks; "
                    f"{hint}"
                ) from None
            if sig.multiplexer_ids:
                raise ConfigError(
                    f"{self.where}: {key}: signal {n} of {msg.name} is multiplexed, which "
                    "replay does not read"
                )
            out.append(sig)
        return tuple(out)

    def dbc_unit(self, key: str, sigs, msg) -> str:
        """The unit the DBC gives the signals ("" when none it knows)."""
        found = {units.normalise(s.unit) for s in sigs if units.known(s.unit or "")}
        if len(found) > 1:
            raise ConfigError(
                f"{self.where}: {key} sums signals of {msg.name} in different units "
                f"({', '.join(sorted(found))}) according to the DBC"
            )
        return found.pop() if found else ""

    def source(self, table: str, key: str, entry: Any, *, name: str) -> Source:
        where, label = self.where, f"{table}.{key}"
        if not isinstance(entry, dict):
            raise ConfigError(f"{where}: {label} must be a table {{message = ..., signal = ...}}")
        for k in entry:
            if k not in ENTRY_KEYS:
                raise unknown_key(where, label, k, ENTRY_KEYS)
        msg = self.message(label, entry.get("message"))
        check_used(self.db, [msg.name], where=f"{where}: {label}")
        if msg.length > 8:
            raise ConfigError(
                f"{where}: {label}: message {msg.name} has {msg.length} bytes (CAN FD); replay "
                "reads classic 8-byte frames"
            )
        sigs = self.signals(label, entry, msg)
        scale = _number(where, label, entry, "scale", 1.0)
        if scale == 0:
            raise ConfigError(
                f"{where}: {label}.scale = 0 would make the input a constant; give the factor "
                "from the DBC's value to the unit (1 when the DBC's factor is right)"
            )
        offset = _number(where, label, entry, "offset", 0.0)
        sign = _number(where, label, entry, "sign", 1.0)
        if sign not in (1.0, -1.0):
            raise ConfigError(f"{where}: {label}.sign must be 1 or -1, got {sign:g}")
        ignore = entry.get("ignore_dbc_unit", False)
        if not isinstance(ignore, bool):
            raise ConfigError(f"{where}: {label}.ignore_dbc_unit must be true or false")
        unit, si_unit, factor = self.unit(label, entry, sigs, msg, key, ignore, table)
        channel = _channel(where, f"{label}.channel", entry.get("channel", self.channel))
        k = sign * factor
        return Source(
            name=name,
            message=msg.name,
            frame_id=int(msg.frame_id),
            extended=bool(msg.is_extended_frame),
            signals=tuple(s.name for s in sigs),
            channel=channel,
            factor=k * scale,
            bias=k * offset,
            unit=unit,
            si_unit=si_unit,
            line=self.lines.get((table, key), 0),
            sign=sign,
            scale=scale,
        )

    def unit(self, label, entry, sigs, msg, key, ignore, table) -> tuple[str, str, float]:
        """(unit converted from, unit converted to, factor) of one entry."""
        where = self.where
        raw = entry.get("unit")
        if raw is not None and not isinstance(raw, str):
            raise ConfigError(f'{where}: {label}.unit must be a string such as "m/s", got {raw!r}')
        declared = units.normalise(raw) if raw is not None else ""
        from_dbc = self.dbc_unit(label, sigs, msg)
        names = "+".join(s.name for s in sigs)
        dims = DIMENSIONS.get(key) if table == "inputs" else None
        allowed = [u for u, (d, _f) in units.UNITS.items() if dims is None or d in dims]
        if raw is not None and declared not in allowed:
            raise ConfigError(
                f"{where}: {label}.unit {raw!r} is not one of {', '.join(allowed)} for this "
                f"{'input' if dims else 'reference'}"
            )
        if declared and from_dbc and declared != from_dbc and not ignore:
            raise ConfigError(
                f"{where}: {label} declares unit {raw!r} but the DBC gives {names} of {msg.name} "
                f"in {from_dbc!r}; drop unit (the DBC's is used) or set ignore_dbc_unit = true "
                "if the DBC is wrong"
            )
        unit = declared or from_dbc
        if not unit:
            if dims is None:  # a reference in a unit we do not know: copied as it is
                return "", (sigs[0].unit or "").strip(), 1.0
            raise ConfigError(
                f"{where}: {label} needs unit = one of {', '.join(allowed)}: the DBC gives "
                f"{names} no unit it knows ({(sigs[0].unit or '').strip()!r})"
            )
        dim, f = units.UNITS[unit]
        if dims is not None and dim not in dims:
            raise ConfigError(
                f"{where}: {label}: the DBC gives {names} of {msg.name} in {unit!r}, which is "
                f"not a unit of this input ({', '.join(allowed)}); check the signal"
            )
        if dims is None:
            return unit, units.SI[dim], f
        if key in WHEEL_INPUTS and dim == "speed":  # linear: through the rolling radius
            f /= self.params.rolling_radius[WHEEL_INPUTS.index(key)]
        if key == "road_wheel_angle":  # the ECU takes the steering-wheel angle
            f *= self.params.steering_ratio
        si = {"acceleration": "m/s^2", "angle": "rad"}.get(dim, "rad/s")
        return unit, si, f
