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

Compiled: ``actuator_update`` is one kernel over the constants ``ap`` (``actuator_params``,
slots ``AP_*``) and the state vector ``state`` (slots ``AS_*``), called by ``Actuators.update``
and, inside the compiled plant step, by ``plant.fused``; its arithmetic is the former
per-step Python's, operation for operation, so the commands are bit-identical.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.jit import kernel
from vecu.common.tomlread import read_toml_file
from vecu.plant.models.base import Command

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
        data = read_toml_file(path)  # binary, not UTF-8, too large: a TOMLDecodeError too
    except OSError as exc:
        raise ConfigError(f"cannot read {path} ({exc.strerror})") from None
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


@kernel
def py_max(a, b):
    """Python's ``max(a, b)`` of two floats: the first unless the second is greater (so the
    signed zeros and NaN come out as Python's)."""
    return b if b > a else a


@kernel
def py_min(a, b):
    """Python's ``min(a, b)`` of two floats: the first unless the second is smaller."""
    return b if b < a else a


# constants ``ap``
AP_MAX_DSWA = 0  # [rad] steering-wheel travel per step (the road wheels' rate limit)
AP_STEER_RATIO = 1  # [-]
AP_G_BRAKE = 2  # [-] brake lag gain per step
AP_G_DRIVE = 3  # [-] powertrain lag gain per step
AP_BRAKE_GAIN = 4  # [N m/N]
AP_BRAKE_FRONT = 5  # [-] brake balance front
AP_DRIVE_FRONT = 6  # [-] drive share front
AP_MAX_TORQUE = 7  # [N m]
AP_MAX_POWER = 8  # [W]
N_AP = 9
# state ``state``
AS_SWA = 0  # [rad] steering-wheel angle after the rate limit
AS_PRESSURE = 1  # [N] lagged pedal force (stands for the line pressure)
AS_DRIVE = 2  # [N m] lagged total drive torque
N_AS = 3


@kernel
def actuator_update(ap, st, swa_demand, drive_demand, pedal_force, omega_driven, delta, drive,
                    brake) -> None:  # fmt: skip
    """One plant step of the actuators' state ``st``; writes the command's ``delta``,
    ``drive`` and ``brake`` (4 each); ``omega_driven`` [rad/s] is the mean speed of the
    driven wheels. Arithmetic as the former per-step Python's, bit for bit."""
    # Steering: rate limit at the road wheels, both fronts the same angle.
    m = ap[AP_MAX_DSWA]
    dswa = py_min(py_max(swa_demand - st[AS_SWA], -m), m)
    st[AS_SWA] += dswa
    d = st[AS_SWA] / ap[AP_STEER_RATIO]
    delta[0] = d
    delta[1] = d
    delta[2] = 0.0
    delta[3] = 0.0
    # Brakes: hydraulic lag, balance front/rear, half per wheel.
    st[AS_PRESSURE] += ap[AP_G_BRAKE] * (py_max(pedal_force, 0.0) - st[AS_PRESSURE])
    tb = ap[AP_BRAKE_GAIN] * st[AS_PRESSURE]
    front = ap[AP_BRAKE_FRONT]
    brake[0] = brake[1] = 0.5 * front * tb
    brake[2] = brake[3] = 0.5 * (1.0 - front) * tb
    # Powertrain: torque and power limits, lag, axle split, open differentials.
    limit = ap[AP_MAX_TORQUE]
    if omega_driven > 1.0:
        limit = py_min(limit, ap[AP_MAX_POWER] / omega_driven)
    demand = py_min(py_max(drive_demand, 0.0), limit)
    st[AS_DRIVE] += ap[AP_G_DRIVE] * (demand - st[AS_DRIVE])
    share = ap[AP_DRIVE_FRONT]
    drive[0] = drive[1] = 0.5 * share * st[AS_DRIVE]
    drive[2] = drive[3] = 0.5 * (1.0 - share) * st[AS_DRIVE]


def actuator_params(params: PlantParams, dt: float) -> np.ndarray:
    """The constants ``ap`` of ``actuator_update`` for plant step ``dt`` [s]."""
    ap = np.zeros(N_AP)
    ap[AP_MAX_DSWA] = params.max_steer_rate * params.steering_ratio * dt
    ap[AP_STEER_RATIO] = params.steering_ratio
    ap[AP_G_BRAKE] = _lag_gain(dt, params.brake_tau)
    ap[AP_G_DRIVE] = _lag_gain(dt, params.drive_tau)
    ap[AP_BRAKE_GAIN] = params.brake_gain
    ap[AP_BRAKE_FRONT] = params.brake_balance_front
    ap[AP_DRIVE_FRONT] = params.drive_share_front
    ap[AP_MAX_TORQUE] = params.max_drive_torque
    ap[AP_MAX_POWER] = params.max_drive_power
    return ap


class Actuators:
    """Steering, brakes and powertrain with their states (filter outputs, ``state``)."""

    def __init__(self, params: PlantParams, dt: float) -> None:
        self.params = params
        self.dt = dt
        self.ap = actuator_params(params, dt)
        self.state = np.zeros(N_AS)
        self.reset()

    def reset(self, swa: float = 0.0) -> None:
        self.state[:] = (swa, 0.0, 0.0)

    @property
    def swa(self) -> float:
        """[rad] steering-wheel angle after the rate limit."""
        return float(self.state[AS_SWA])

    @property
    def pressure(self) -> float:
        """[N] lagged pedal force (stands for the line pressure)."""
        return float(self.state[AS_PRESSURE])

    @property
    def drive(self) -> float:
        """[N m] lagged total drive torque."""
        return float(self.state[AS_DRIVE])

    def update(
        self,
        swa_demand: float,
        drive_demand: float,
        pedal_force: float,
        omega_driven: float,
        cmd: Command,
    ) -> None:
        """One plant step; ``omega_driven`` [rad/s] is the mean speed of the driven wheels."""
        actuator_update(self.ap, self.state, swa_demand, drive_demand, pedal_force,
                        omega_driven, cmd.delta, cmd.drive, cmd.brake)  # fmt: skip
        cmd.swa = float(self.state[AS_SWA])
