"""``--vary``: the car and sensor offsets of one Monte Carlo draw, as one line of text.

    vecu run --vary "mass=1.052; cg_height=0.97; friction=0.91; gyro_offset=0.2"

Plant factors (``plant.variation``: the car varies, the ECU keeps its calibration):
``mass``, ``cg_height``, ``friction``, ``tire_stiffness`` (1 = nominal). Sensor offsets, added
to those of ``--sensors`` (only where that sensor is modelled, i.e. not ``ideal``):
``gyro_offset`` [deg/s], ``ay_offset`` and ``ax_offset`` [m/s^2]. ``vecu campaign`` writes
this line for each drawn run, with numbers that read back to the same floats.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from vecu.common.errors import ConfigError
from vecu.plant.sensors.config import SensorConfig
from vecu.plant.variation import KEYS as PLANT_KEYS
from vecu.plant.variation import Variation, variation_from

# key -> (ImuConfig field, factor to its unit)
OFFSETS: dict[str, tuple[str, float]] = {
    "gyro_offset": ("offset_yaw_rate", math.pi / 180.0),  # deg/s -> rad/s
    "ay_offset": ("offset_ay", 1.0),  # m/s^2
    "ax_offset": ("offset_ax", 1.0),  # m/s^2
}
OFFSET_LIMIT = {"gyro_offset": 10.0, "ay_offset": 3.0, "ax_offset": 3.0}  # |value| at most
KEYS = (*PLANT_KEYS, *OFFSETS)


@dataclass(frozen=True)
class Vary:
    """One draw: the plant's variation and the sensor offsets (in the spec's units)."""

    plant: Variation = field(default_factory=Variation)
    offsets: dict[str, float] = field(default_factory=dict)

    def sensors(self, cfg: SensorConfig) -> SensorConfig:
        """``cfg`` with the offsets added to its IMU's."""
        if not self.offsets:
            return cfg
        imu = cfg.imu
        changes = {
            OFFSETS[k][0]: getattr(imu, OFFSETS[k][0]) + v * OFFSETS[k][1]
            for k, v in self.offsets.items()
        }
        return dataclasses.replace(cfg, imu=dataclasses.replace(imu, **changes))


def format_vary(values: dict[str, float]) -> str:
    """The ``--vary`` text of ``values`` (``repr`` of each float: it reads back exactly)."""
    return "; ".join(f"{k}={float(v)!r}" for k, v in values.items())


def vary_values(spec: str, option: str = "--vary") -> dict[str, float]:
    """``{key: value}`` of a ``--vary`` spec (one-sentence ``ConfigError`` when malformed)."""
    out: dict[str, float] = {}
    for part in spec.replace(",", ";").split(";"):
        part = part.strip()
        if not part:
            continue
        key, eq, val = part.partition("=")
        key = key.strip()
        if not eq:
            raise ConfigError(f"{option}: {part!r} is not KEY=VALUE")
        if key not in KEYS:
            raise ConfigError(f"{option}: unknown key {key!r}; valid keys: {', '.join(KEYS)}")
        try:
            v = float(val)
        except ValueError:
            raise ConfigError(f"{option}: {key} = {val.strip()!r} is not a number") from None
        if not math.isfinite(v):
            raise ConfigError(f"{option}: {key} must be finite, got {val.strip()}")
        if key in OFFSET_LIMIT and abs(v) > OFFSET_LIMIT[key]:
            raise ConfigError(f"{option}: |{key}| must be at most {OFFSET_LIMIT[key]}, got {v}")
        out[key] = v
    return out


def make_vary(values: dict[str, float], option: str = "--vary") -> Vary:
    """The ``Vary`` of ``{key: value}`` (checked as ``vary_values`` does)."""
    plant = {k: v for k, v in values.items() if k in PLANT_KEYS}
    offsets = {k: float(v) for k, v in values.items() if k in OFFSETS}
    try:
        variation = variation_from(plant)
    except ConfigError as exc:
        raise ConfigError(f"{option}: {exc}") from None
    return Vary(variation, offsets)


def parse_vary(spec: str, option: str = "--vary") -> Vary:
    """A ``--vary`` spec read into a ``Vary``."""
    return make_vary(vary_values(spec, option), option)
