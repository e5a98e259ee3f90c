"""The contract limits of ``vecu hil-check``: a TOML file, the shipped default underneath.

A user's file needs only the keys it changes; every other key keeps the shipped value
(``tools/hil/tolerances/default.toml``, which documents each key and its unit). Sections:
``cycle_time``, ``e2e``, ``latency``, ``timeout``, ``values`` (with one ``values.NAME`` table
per compared quantity: vx vy yaw_rate sideslip torque fx fy fz). An unknown section or key,
a non-number or a negative limit is a ``ConfigError`` of one sentence.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml

DEFAULT_PATH = Path(__file__).with_name("tolerances") / "default.toml"
SECTIONS = ("cycle_time", "e2e", "latency", "timeout", "values")
VALUE_KEYS = ("max_abs", "rms")


@dataclass(frozen=True)
class Tolerances:
    cycle_time: dict[str, float]
    e2e: dict[str, float]
    latency: dict[str, float]
    timeout: dict[str, float]
    values: dict[str, float]  # settle_s, resettle_s, min_valid_fraction
    quantities: dict[str, dict[str, float]]  # NAME -> {max_abs, rms}
    source: str

    def as_dict(self) -> dict:
        return {
            "source": self.source,
            **{s: dict(getattr(self, s)) for s in SECTIONS},
            "quantities": copy.deepcopy(self.quantities),
        }


def _read(path: Path) -> dict:
    try:
        return read_toml(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"tolerances file {str(path)!r} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"tolerances file {str(path)!r} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(f"tolerances file {str(path)!r} cannot be read: {exc.strerror}") from None


def _number(where: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise ConfigError(f"tolerance {where} must be a non-negative number, got {v!r}")
    return float(v)


def load(path: str | Path | None = None) -> Tolerances:
    """The shipped limits, overridden by the keys of ``path`` (if given)."""
    base = _read(DEFAULT_PATH)
    src = str(DEFAULT_PATH)
    if path is not None:
        user = _read(Path(path))
        src = str(path)
        for sec, body in user.items():
            if sec not in base or not isinstance(body, dict):
                raise ConfigError(
                    f"unknown section [{sec}] in the tolerances file {src!r}; "
                    f"known: {', '.join(SECTIONS)}"
                )
            for key, val in body.items():
                if sec == "values" and isinstance(val, dict):
                    bad = set(val) - set(VALUE_KEYS)
                    if key not in base["values"] or bad:
                        raise ConfigError(
                            f"unknown entry values.{key} {sorted(bad) if bad else ''} in the "
                            f"tolerances file {src!r}"
                        )
                    base["values"][key].update(val)
                elif key not in base[sec] or isinstance(base[sec][key], dict):
                    raise ConfigError(f"unknown key {sec}.{key} in the tolerances file {src!r}")
                else:
                    base[sec][key] = val
    sections = {}
    quantities = {}
    for sec in SECTIONS:
        sections[sec] = {}
        for key, val in base[sec].items():
            if isinstance(val, dict):
                quantities[key] = {k: _number(f"values.{key}.{k}", v) for k, v in val.items()}
            else:
                sections[sec][key] = _number(f"{sec}.{key}", val)
    return Tolerances(**sections, quantities=quantities, source=src)
