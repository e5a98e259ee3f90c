"""Units a mapping (or a DBC) may give, their dimension and their factor to SI.

``normalise`` turns the spellings found in real DBCs into one name ("kph", "km/hr" ->
"km/h"; "m/s/s", "m/s2", "m/s²" -> "m/s^2"; "°" -> "deg"); ``known`` says whether a name is
one of ``UNITS``. SI units of the dimensions: speed m/s, angular speed rad/s, angle rad,
acceleration m/s^2.
"""

from __future__ import annotations

import math

G0 = 9.80665  # [m/s^2] standard gravity, for accelerations given in g

# unit -> (dimension, factor to the dimension's SI unit)
UNITS: dict[str, tuple[str, float]] = {
    "m/s": ("speed", 1.0),
    "km/h": ("speed", 1.0 / 3.6),
    "mph": ("speed", 0.44704),
    "rad/s": ("angular_speed", 1.0),
    "deg/s": ("angular_speed", math.pi / 180.0),
    "rpm": ("angular_speed", 2.0 * math.pi / 60.0),
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "m/s^2": ("acceleration", 1.0),
    "g": ("acceleration", G0),
}
SI = {"speed": "m/s", "angular_speed": "rad/s", "angle": "rad", "acceleration": "m/s^2"}
_ALIASES = {
    "kph": "km/h",
    "km/hr": "km/h",
    "kmh": "km/h",
    "m/s/s": "m/s^2",
    "m/s2": "m/s^2",
    "m/s**2": "m/s^2",
    "m/sec^2": "m/s^2",
    "mps2": "m/s^2",
    "mps": "m/s",
    "m/sec": "m/s",
    "rad/sec": "rad/s",
    "deg/sec": "deg/s",
    "degree/s": "deg/s",
    "degrees/s": "deg/s",
    "°/s": "deg/s",
    "1/min": "rpm",
    "r/min": "rpm",
    "degree": "deg",
    "degrees": "deg",
    "°": "deg",
    "radian": "rad",
    "radians": "rad",
}


def normalise(unit: str | None) -> str:
    """One spelling per unit (lower case, aliases resolved); "" for none."""
    if unit is None:
        return ""
    u = unit.strip().lower().replace(" ", "").replace("²", "^2")
    return _ALIASES.get(u, u)


def known(unit: str) -> bool:
    return normalise(unit) in UNITS


def dimension(unit: str) -> str | None:
    entry = UNITS.get(normalise(unit))
    return entry[0] if entry else None


def to_si(unit: str) -> float:
    """Factor from ``unit`` to its dimension's SI unit (``KeyError`` for an unknown unit)."""
    return UNITS[normalise(unit)][1]


# a speed reading r times the true one: (r, the likely mistake)
_SPEED_MISTAKES = (
    (1 / 3.6, "a km/h factor applied twice, or m/s read as km/h"),
    (3.6, "km/h read as m/s"),
    (1 / 1.609344, "mph read as km/h"),
    (1.609344, "km/h read as mph"),
    (1 / 0.44704, "mph read as m/s"),
    (0.44704, "m/s read as mph"),
)


def speed_factor_name(ratio: float) -> str:
    """The unit mistake a speed reading ``ratio`` times the true one points to ("" none)."""
    for f, text in _SPEED_MISTAKES:
        if ratio > 0 and abs(math.log(ratio / f)) < 0.03:
            return text
    return ""


def scale_as_unit(scale: float) -> str:
    """The unit conversion a mapping's ``scale`` looks like ("km/h -> m/s"), "" for none."""
    for unit, (dim, f) in UNITS.items():
        si = SI[dim]
        if f == 1.0 or scale <= 0:
            continue
        if abs(math.log(scale / f)) < 0.01:
            return f"{unit} -> {si}"
        if abs(math.log(scale * f)) < 0.01:
            return f"{si} -> {unit}"
    return ""
