"""Actuators of the plant: steering system, hydraulic brakes, powertrain.

They turn the driver's demands into the per-wheel ``Command`` every vehicle model takes.

Inputs (per plant step, from ``plant.driver``):
    swa_demand     [rad]  steering-wheel angle the driver asks for (ISO, positive left)
    drive_demand   [N m]  total drive torque at the wheels (>= 0)
    pedal_force    [N]    brake pedal force (>= 0)
Output (``plant.models.base.Command``, filled in place):
    swa [rad]; delta 4 [rad]: front road-wheel angles ``swa / steering_ratio`` (both fronts the
    same: the multi-body model has one front angle, no Ackermann), rears 0;
    drive 4 [N m]; brake 4 [N m] (magnitudes).

Models:
    steering    swa rate-limited so that the road wheels turn at most ``max_steer_rate`` (the
                multi-body model's own limit, so both models see the same angles)
    brakes      first-order hydraulic lag ``tau_b dp/dt = F - p`` on the pedal force, torque
                ``brake_gain p`` split ``brake_balance_front`` / rest, half per wheel
    powertrain  demand clipped to ``max_drive_torque`` and ``max_drive_power / w_driven``,
                first-order lag ``drive_tau``, split ``drive_share_front`` / rest, half per
                wheel (open differentials, equal torque)
The lags are discretised exactly for a step held input: ``y += (1 - exp(-dt/tau)) (u - y)``.

Parameters: ``plant/params/vehicle<N>.toml`` for CommonRoad vehicle N (``load_plant_params``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from common.errors import ConfigError
from common.tomlread import read_toml
from plant.models.base import Command

PARAMS_DIR = Path(__file__).parent / "params"


@dataclass(frozen=True)
class PlantParams:
    """Plant-side vehicle parameters (see ``plant/params/vehicle2.toml`` for units)."""

    steering_ratio: float  # [-]
    max_steer_rate: float  # [rad/s] at the road wheels
    brake_gain: float  # [N m/N]
    brake_balance_front: float  # [-]
    brake_tau: float  # [s]
    drive_share_front: float  # [-]
    max_drive_torque: float  # [N m]
    max_drive_power: float  # [W]
    drive_tau: float  # [s]
    rolling_resistance: float  # [-]


_RANGES = {
    "steering_ratio": (1.0, 40.0),
    "max_steer_rate": (0.01, 10.0),
    "brake_gain": (0.0, 50.0),
    "brake_balance_front": (0.0, 1.0),
    "brake_tau": (1e-4, 1.0),
    "drive_share_front": (0.0, 1.0),
    "max_drive_torque": (0.0, 20000.0),
    "max_drive_power": (1.0, 2e6),
    "drive_tau": (1e-4, 5.0),
    "rolling_resistance": (0.0, 0.1),
}


def load_plant_params(vehicle: int) -> PlantParams:
    """Read ``plant/params/vehicle<vehicle>.toml``; a bad file raises ``ConfigError``."""
    path = PARAMS_DIR / f"vehicle{vehicle}.toml"
    if not path.is_file():
        have = sorted(p.stem.removeprefix("vehicle") for p in PARAMS_DIR.glob("vehicle*.toml"))
        raise ConfigError(
            f"no plant parameters for vehicle {vehicle!r} ({path} is missing); "
            f"available: {', '.join(have)}"
        )
    try:
        data = read_toml(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    values = {}
    for f in fields(PlantParams):
        v = data.get(f.name)
        lo, hi = _RANGES[f.name]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"{path}: field '{f.name}' is missing or not a number")
        if not lo <= v <= hi:
            raise ConfigError(f"{path}: field '{f.name}' = {v} is outside [{lo}, {hi}]")
        values[f.name] = float(v)
    return PlantParams(**values)


def _lag_gain(dt: float, tau: float) -> float:
    return 1.0 - math.exp(-dt / tau)


class Actuators:
    """Steering, brakes and powertrain with their states (filter outputs)."""

    def __init__(self, params: PlantParams, dt: float) -> None:
        self.params = params
        self.dt = dt
        self._max_dswa = params.max_steer_rate * params.steering_ratio * dt  # [rad] per step
        self._g_brake = _lag_gain(dt, params.brake_tau)
        self._g_drive = _lag_gain(dt, params.drive_tau)
        self.reset()

    def reset(self, swa: float = 0.0) -> None:
        self.swa = swa  # [rad] steering-wheel angle after the rate limit
        self.pressure = 0.0  # [N] lagged pedal force (stands for the line pressure)
        self.drive = 0.0  # [N m] lagged total drive torque

    def update(
        self,
        swa_demand: float,
        drive_demand: float,
        pedal_force: float,
        omega_driven: float,
        cmd: Command,
    ) -> None:
        """One plant step; ``omega_driven`` [rad/s] is the mean speed of the driven wheels."""
        p = self.params
        # Steering: rate limit at the road wheels, both fronts the same angle.
        dswa = min(max(swa_demand - self.swa, -self._max_dswa), self._max_dswa)
        self.swa += dswa
        delta = self.swa / p.steering_ratio
        cmd.swa = self.swa
        cmd.delta[0] = delta
        cmd.delta[1] = delta
        cmd.delta[2] = 0.0
        cmd.delta[3] = 0.0
        # Brakes: hydraulic lag, balance front/rear, half per wheel.
        self.pressure += self._g_brake * (max(pedal_force, 0.0) - self.pressure)
        tb = p.brake_gain * self.pressure
        cmd.brake[0] = cmd.brake[1] = 0.5 * p.brake_balance_front * tb
        cmd.brake[2] = cmd.brake[3] = 0.5 * (1.0 - p.brake_balance_front) * tb
        # Powertrain: torque and power limits, lag, axle split, open differentials.
        limit = p.max_drive_torque
        if omega_driven > 1.0:
            limit = min(limit, p.max_drive_power / omega_driven)
        demand = min(max(drive_demand, 0.0), limit)
        self.drive += self._g_drive * (demand - self.drive)
        cmd.drive[0] = cmd.drive[1] = 0.5 * p.drive_share_front * self.drive
        cmd.drive[2] = cmd.drive[3] = 0.5 * (1.0 - p.drive_share_front) * self.drive
