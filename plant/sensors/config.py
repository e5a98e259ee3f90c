"""Configuration of the sensor models: one frozen dataclass per sensor, two presets and a
TOML loader.

Every sensor has an ``enabled`` switch: off means *ideal* (the sensor reports the sampled
truth, no edge timing, no noise, no bias, no gravity). With ``enabled`` on, each effect has its
own knob (a sigma of 0 switches that effect off). Noise sigmas are per 100 Hz sample (the
standard deviation of one reported value); a white-noise density ``N`` [unit/sqrt(Hz)] gives
``sigma = N * sqrt(50 Hz)`` at 100 Hz.

The realistic preset is a mid-range ESC-class sensor set (48-tooth active ABS sensor with
1 us capture timer and 0.3 % tooth-pitch error, MEMS IMU with a few centi-m/s^2 of noise and
bias). The numbers are plausible, not a data sheet; change them in a TOML file (``load_toml``).

``faults`` (``plant.sensors.faults``: kinds, units) are applied after the sensor models, in
the order given; a TOML file gives them as ``[[fault]]`` tables. ``schedule``
(``plant.broadcast_schedule``): each sender's phase and jitter on the bus, ``[schedule.imu]``
etc.; the default sends every frame at its sample instant.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml_file
from vecu.plant.broadcast_schedule import Schedule, parse_schedule
from vecu.plant.sensors.faults import KINDS, WHEEL_GROUPS, SensorFault, check


@dataclass(frozen=True)
class AbsConfig:
    """Toothed-wheel ABS sensor and the ABS ECU's period measurement (``abs_wheel``)."""

    enabled: bool = True  # False: ideal |omega| at the sample instant, quality always OK
    teeth: int = 48  # [-] teeth per revolution (one edge per tooth)
    pitch_error: float = 0.003  # [-] sigma of each tooth edge's angular error, fraction of pitch
    window_ns: int = 10_000_000  # [ns] measurement window ending at the sample instant
    degraded_age_ns: int = 50_000_000  # [ns] a period older than this -> quality DEGRADED
    timeout_ns: int = 100_000_000  # [ns] no edge for this long -> NOT_AVAILABLE (standstill)
    timer_res_ns: int = 1_000  # [ns] resolution of the edge capture timer (timestamps floor)
    ring: int = 256  # [-] edge timestamps kept per wheel (>= edges in one window + 2)


@dataclass(frozen=True)
class ImuConfig:
    """Body IMU: accelerometers x, y and the yaw-rate gyro (``plant.sensors.imu``)."""

    enabled: bool = True  # False: ideal kinematic ax, ay and yaw rate
    sigma_ax: float = 0.03  # [m/s^2] white noise per sample
    sigma_ay: float = 0.03  # [m/s^2]
    sigma_yaw_rate: float = 0.001  # [rad/s]
    bias_sigma_ax: float = 0.02  # [m/s^2] sigma of the constant bias drawn once from the seed
    bias_sigma_ay: float = 0.02  # [m/s^2]
    bias_sigma_yaw_rate: float = 0.0005  # [rad/s]
    gravity: bool = True  # add the gravity components of roll and pitch (and the gyro tilt)
    # fixed offsets added to the drawn biases (a mounting error, a sensor out of calibration);
    # may be negative. The "offsets" preset sets a gyro and an ay offset.
    offset_ax: float = 0.0  # [m/s^2]
    offset_ay: float = 0.0  # [m/s^2]
    offset_yaw_rate: float = 0.0  # [rad/s]


@dataclass(frozen=True)
class SasConfig:
    """Steering-angle sensor at the column (``plant.sensors.sas``)."""

    enabled: bool = True  # False: ideal steering-wheel angle
    sigma: float = 0.0005  # [rad] white noise per sample
    resolution: float = 0.0  # [rad] the sensor's own step (0: none; the DBC LSB is the codec's)


@dataclass(frozen=True)
class SensorConfig:
    """The whole sensor set."""

    abs: AbsConfig = field(default_factory=AbsConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    sas: SasConfig = field(default_factory=SasConfig)
    faults: tuple[SensorFault, ...] = ()  # applied in this order after the sensor models
    # when each sender's frame leaves after its sample instant (plant.broadcast_schedule)
    schedule: Schedule = field(default_factory=Schedule)

    @classmethod
    def ideal(cls) -> SensorConfig:
        """Every sensor off: the frames carry the sampled truth (then the DBC quantization)."""
        return cls(AbsConfig(enabled=False), ImuConfig(enabled=False), SasConfig(enabled=False))

    @classmethod
    def realistic(cls) -> SensorConfig:
        """The defaults above: edge timing, pitch error, noise, bias, gravity."""
        return cls()


MAX_TEETH = 1000  # [-] beyond any ABS tone wheel
MAX_RING = 65_536  # [-] edge slots per wheel (memory: 8 bytes each)
MAX_SETTING = 1e15  # largest magnitude of any setting (ns as int64, no float overflow)


def offsets() -> SensorConfig:
    """The realistic set with a gyro offset of 0.5 deg/s and an ay offset of 0.1 m/s^2.

    Within what a production estimator must absorb (its plausible range is 2 deg/s and
    0.5 m/s^2, ecu.runtime.slots G_OFS_*), on top of the realistic preset's drawn biases.
    """
    imu = dataclasses.replace(ImuConfig(), offset_ay=0.1, offset_yaw_rate=0.5 * math.pi / 180.0)
    return SensorConfig(imu=imu)


PRESETS = {"ideal": SensorConfig.ideal, "realistic": SensorConfig.realistic, "offsets": offsets}
SIGNED = {"offset_ax", "offset_ay", "offset_yaw_rate"}  # settings that may be negative


def _section(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: [{where.rsplit(':', 1)[-1]}] must be a table of settings.")
    known = {f.name: f for f in dataclasses.fields(cls)}
    for key, val in data.items():
        if key not in known:
            raise ConfigError(
                f"{where}: unknown setting {key!r}; known settings: {', '.join(known)}."
            )
        want = type(getattr(cls(), key))
        if want is float and isinstance(val, int) and not isinstance(val, bool):
            val = data[key] = float(val)  # an integer where a float goes: checked as one
        if not isinstance(val, want) or (want is int and isinstance(val, bool)):
            raise ConfigError(f"{where}: {key} must be a {want.__name__}, got {val!r}.")
        if want in (int, float) and not math.isfinite(val):  # nan passes every comparison
            raise ConfigError(f"{where}: {key} must be a finite number, got {val!r}.")
        if want in (int, float) and val < 0 and key not in SIGNED:
            raise ConfigError(f"{where}: {key} must not be negative, got {val!r}.")
        if want in (int, float) and abs(val) > MAX_SETTING:  # the models' int64 and float64
            raise ConfigError(f"{where}: {key} = {val:.6g} is beyond {MAX_SETTING:g}.")
    return cls(**data)


def load_toml(path: str | Path, base: str = "realistic") -> SensorConfig:
    """Read a sensor configuration from TOML: optional ``base = "ideal"|"realistic"`` and
    tables ``[abs]``, ``[imu]``, ``[sas]`` that override the base preset's fields, and an
    array of ``[[fault]]`` tables (``plant.sensors.faults``), applied in the file's order:

        [[fault]]
        kind = "wheel_scale"
        wheels = ["RR"]        # names FL FR RL RR or the words front rear left right all
        size = 0.015
        onset = 2.0            # [s] (default 0); end = 5.0 [s] optional, exclusive

    and ``[schedule.abs|imu|sas]`` tables (``phase_ms``, ``jitter_ms``, ``jitter``:
    ``plant.broadcast_schedule``).

    Raises ``ConfigError`` (one sentence) for a missing file, bad TOML or an unknown key.
    """
    p = Path(path)
    try:
        data = read_toml_file(p)  # binary, not UTF-8, too large: a TOMLDecodeError too
    except FileNotFoundError:
        raise ConfigError(f"sensor configuration file {str(p)!r} does not exist.") from None
    except IsADirectoryError:
        raise ConfigError(f"{str(p)!r} is a folder, not a sensor configuration file.") from None
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise ConfigError(f"cannot read sensor configuration {str(p)!r} ({why}).") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"sensor configuration {str(p)!r} is not valid TOML: {exc}.") from None
    base = data.pop("base", base)
    if base not in PRESETS:
        raise ConfigError(f"{p}: base must be one of {', '.join(PRESETS)}, got {base!r}.")
    cfg = PRESETS[base]()
    parts = {"abs": AbsConfig, "imu": ImuConfig, "sas": SasConfig}
    kwargs: dict[str, Any] = {}
    for key, val in data.items():
        if key == "fault":
            kwargs["faults"] = _faults(val, p)
            continue
        if key == "schedule":
            kwargs["schedule"] = parse_schedule(val, str(p))
            continue
        if key not in parts:
            raise ConfigError(
                f"{p}: unknown section {key!r}; expected base, [abs], [imu], [sas], "
                "[schedule.*] or [[fault]]."
            )
        merged = {**dataclasses.asdict(getattr(cfg, key)), **val} if isinstance(val, dict) else val
        kwargs[key] = _section(parts[key], merged, f"{p}:{key}")
    cfg = dataclasses.replace(cfg, **kwargs)
    validate(cfg)
    return cfg


FAULT_KEYS = ("kind", "wheels", "size", "onset", "end", "cycles", "sender")


def _faults(data: Any, p: Path) -> tuple[SensorFault, ...]:
    """The ``[[fault]]`` tables of a sensor file, each checked (``_fault``)."""
    if not isinstance(data, list) or not all(isinstance(t, dict) for t in data):
        raise ConfigError(
            f"{p}: fault must be an array of tables; write each fault as a [[fault]] table."
        )
    return tuple(_fault(t, f"{p}: fault {i + 1}") for i, t in enumerate(data))


def _fault(t: dict[str, Any], where: str) -> SensorFault:
    kind = t.get("kind")
    if kind is None:
        raise ConfigError(f"{where}: missing key 'kind'; give one of {', '.join(KINDS)}.")
    if not isinstance(kind, str) or kind not in KINDS:
        raise ConfigError(f"{where}: unknown kind {kind!r}; known kinds: {', '.join(KINDS)}.")
    k, at = KINDS[kind], f"{where} ({kind})"
    allowed = ("kind", "onset", "end", *k.keys)
    for key in t:
        if key not in FAULT_KEYS:
            raise ConfigError(
                f"{at}: unknown key {key!r}; a fault's keys are {', '.join(FAULT_KEYS)}."
            )
        if key not in allowed:
            raise ConfigError(
                f"{at}: this kind does not use {key!r}; remove it (its keys: {', '.join(allowed)})."
            )
    for key in k.required:
        if key not in t:
            raise ConfigError(
                f"{at}: missing key {key!r}; this kind needs {', '.join(k.required)}."
            )
    for key in ("size", "onset", "end"):
        val = t.get(key, 0.0)
        if isinstance(val, bool) or not isinstance(val, int | float) or not math.isfinite(val):
            raise ConfigError(f"{at}: {key} must be a finite number, got {val!r}.")
    cycles, sender = t.get("cycles", 1), t.get("sender", "")
    if type(cycles) is not int:
        raise ConfigError(f"{at}: cycles must be an integer number of samples, got {cycles!r}.")
    if not isinstance(sender, str):
        raise ConfigError(f"{at}: sender must be a string, got {sender!r}.")
    end = t.get("end")
    f = SensorFault(kind, _wheels(t.get("wheels", []), at), float(t.get("size", 0.0)),
                    float(t.get("onset", 0.0)), None if end is None else float(end),
                    cycles, sender)  # fmt: skip
    check(f, where)
    return f


def _wheels(val: Any, at: str) -> tuple[str, ...]:
    """Wheel names and group words (``front``, ``rear``, ...) as a tuple of names."""
    if isinstance(val, str):
        val = [val]
    if not isinstance(val, list) or not all(isinstance(w, str) for w in val):
        raise ConfigError(
            f"{at}: wheels must be a list of wheel names (FL, FR, RL, RR) or words "
            f"({', '.join(WHEEL_GROUPS)}), got {val!r}."
        )
    return tuple(n for w in val for n in WHEEL_GROUPS.get(w, (w,)))


def validate(cfg: SensorConfig) -> None:
    """Raise ``ConfigError`` for settings the models cannot run with."""
    a = cfg.abs
    if not 2 <= a.teeth <= MAX_TEETH:
        raise ConfigError(f"abs.teeth must be 2 .. {MAX_TEETH}, got {a.teeth}.")
    if not 0.0 <= a.pitch_error < 0.1:
        raise ConfigError(
            f"abs.pitch_error is a fraction of the tooth pitch and must be in [0, 0.1), "
            f"got {a.pitch_error}."
        )
    if a.window_ns <= 0 or a.timer_res_ns <= 0 or a.timeout_ns <= a.window_ns:
        raise ConfigError(
            "abs.window_ns and abs.timer_res_ns must be positive and abs.timeout_ns longer "
            "than the window."
        )
    if not 8 <= a.ring <= MAX_RING:
        raise ConfigError(f"abs.ring must be 8 .. {MAX_RING} edges, got {a.ring}.")
    if not isinstance(cfg.faults, tuple):
        raise ConfigError(f"faults must be a tuple of SensorFault, got {cfg.faults!r}.")
    for i, f in enumerate(cfg.faults):
        check(f, f"faults[{i}]")
