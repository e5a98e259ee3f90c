"""One entry of a mapping's ``[inputs]`` or ``[reference]``, checked against the car's DBC.

An entry names a message and one or more signals of the car's DBC (``tools.mapping.file``:
the file's format) and says how their sum becomes the input's value; ``EntryReader.source``
checks it (the message and its signals exist and can be read, the unit agrees with the DBC's)
and returns it as a linear map, ``Source``:

    value = sign * unit_factor * (scale * (x_1 + ... + x_n) + offset)   x: the DBC's values

unit_factor converts the unit to the input's SI unit (``units.UNITS``; a linear wheel speed
through that wheel's rolling radius, a road-wheel angle through the steering ratio). Every
mistake is a ``ConfigError`` of one sentence naming the entry; an unknown key names the
nearest valid one.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any

from vecu.common.errors import ConfigError
from vecu.ecu.observer.params import VehicleParams
from vecu.tools.mapping import units
from vecu.tools.mapping.dbcload import check_used

WHEEL_INPUTS = ("ws_fl", "ws_fr", "ws_rl", "ws_rr")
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


def unknown_key(where: str, what: str, key: str, allowed) -> ConfigError:
    near = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.5)
    hint = f"did you mean {near[0]!r}?" if near else f"expected one of {', '.join(allowed)}"
    return ConfigError(f"{where}: unknown key {key!r} in {what}; {hint}")


def channel_name(where: str, key: str, v: Any) -> str | None:
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, str | int):
        raise ConfigError(f'{where}: {key} must be a channel name such as "can0", got {v!r}')
    return str(v)


def _number(where: str, key: str, entry: dict, field_: str, default: float) -> float:
    v = entry.get(field_, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{where}: {key}.{field_} must be a number, got {v!r}")
    return float(v)


@dataclass
class EntryReader:
    """Reads the entries of one mapping file against the car's cantools database ``db``."""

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
        channel = channel_name(where, f"{label}.channel", entry.get("channel", self.channel))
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
