"""The one interface every vehicle model of the plant implements.

A model integrates the vehicle over one fixed step ``dt`` with the inputs held (zero-order hold)
and then fills its ground-truth vector ``truth`` (``plant.truth`` slots, ISO 8855: x forward,
y left, z up, yaw and steering positive to the left; SI units) in place.

Input per step (``Command``, filled in place by ``plant.actuators``):
    swa        [rad]  steering-wheel angle (ISO, positive left); reported as truth only
    delta   4  [rad]  road-wheel angles FL, FR, RL, RR after the steering system (ISO)
    drive   4  [N m]  drive torque at each wheel (>= 0 drives the car forward)
    brake   4  [N m]  brake torque magnitude at each wheel (>= 0, opposes the rotation)

The resultant wheel torque of the paper's eq. 2, ``Iw dw/dt = -R Fx + T``, is
``T = drive - brake - f_rr R Fz`` (rolling resistance belongs in T, SPEC erratum 9), computed by
``resultant_torque`` so that every model uses the same definition; it is reported in
``truth[TORQUE + k]``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from vecu.common.jit import kernel

N_WHEELS = 4


class ModelRangeError(RuntimeError):
    """The vehicle model left the range it can simulate (e.g. a spin or a stopped wheel)."""


class Command:
    """Actuator outputs for one plant step (preallocated, overwritten every step)."""

    __slots__ = ("brake", "delta", "drive", "swa")

    def __init__(self) -> None:
        self.swa = 0.0  # [rad] steering-wheel angle
        self.delta = np.zeros(N_WHEELS)  # [rad] road-wheel angles
        self.drive = np.zeros(N_WHEELS)  # [N m] drive torques
        self.brake = np.zeros(N_WHEELS)  # [N m] brake torque magnitudes


@kernel
def resultant_torque(drive, brake, fz, radius: float, f_rr: float, out) -> None:
    """``out[k] = drive_k - brake_k - f_rr R Fz_k`` [N m] (the paper's T_ij of eq. 2).

    The brake is a friction torque opposing a forward-rolling wheel; no scenario stops a wheel
    (the multi-body model forbids negative spin and clamps a locked wheel at zero).
    """
    for k in range(4):
        out[k] = drive[k] - brake[k] - f_rr * radius * fz[k]


@runtime_checkable
class VehicleModel(Protocol):
    """A vehicle model of the plant.

    ``truth`` is allocated once by the model and filled in place after ``reset`` and after every
    ``step``; callers keep a reference to it (a view, never reassigned).
    """

    name: str
    truth: np.ndarray  # ``plant.truth`` vector, ISO 8855, SI
    mass: float  # [kg] total mass
    radius: float  # [m] wheel radius of the wheel equation (R in Iw dw/dt = -R Fx + T)
    wheel_inertia: float  # [kg m^2] Iw
    wheelbase: float  # [m]

    def reset(self, vx0: float, yaw0: float = 0.0) -> None:
        """Straight-line start at ``vx0`` [m/s], heading ``yaw0`` [rad], wheels rolling freely."""
        ...

    def step(self, dt: float, cmd: Command) -> None:
        """Advance by ``dt`` [s] with ``cmd`` held, then refresh ``truth``."""
        ...
