"""Ground-truth vector of the plant, in ISO 8855 (x forward, y left, z up; yaw, steering
positive to the left), SI units. Every vehicle model fills one of these after each step;
sensor models and the truth broadcaster read it.

Per-wheel quantities are four consecutive slots in the order FL, FR, RL, RR
(``WHEELS``); ``TRUTH[OMEGA + k]`` is wheel ``k``.
"""

from __future__ import annotations

import numpy as np

WHEELS = ("FL", "FR", "RL", "RR")

# Chassis, centre of gravity, body frame
VX = 0  # [m/s] longitudinal speed
VY = 1  # [m/s] lateral speed, left positive
YAW_RATE = 2  # [rad/s]
YAW = 3  # [rad] yaw angle, unwrapped
SIDESLIP = 4  # [rad] atan2(Vy, Vx)
AX = 5  # [m/s^2] kinematic longitudinal acceleration dVx/dt - r Vy (no gravity)
AY = 6  # [m/s^2] kinematic lateral acceleration dVy/dt + r Vx (no gravity)
ROLL = 7  # [rad] roll angle of the sprung mass, positive right side down (ISO)
PITCH = 8  # [rad] pitch angle, positive nose down (ISO)
POS_X = 9  # [m] position in the ground frame
POS_Y = 10  # [m]
SWA = 11  # [rad] steering-wheel angle
# Per wheel (4 slots each)
OMEGA = 12  # [rad/s] wheel angular speed
DELTA = 16  # [rad] road-wheel steering angle
FX = 20  # [N] longitudinal tire force, wheel frame
FY = 24  # [N] lateral tire force, wheel frame
FZ = 28  # [N] vertical load
TORQUE = 32  # [N m] resultant wheel torque T = drive - brake - rolling resistance
N_TRUTH = 36

NAMES = (
    ["vx", "vy", "yaw_rate", "yaw", "sideslip", "ax", "ay", "roll", "pitch", "pos_x", "pos_y"]
    + ["swa"]
    + [f"{q}_{w}" for q in ("omega", "delta", "fx", "fy", "fz", "torque") for w in WHEELS]
)
assert len(NAMES) == N_TRUTH


def new_truth() -> np.ndarray:
    """A zeroed truth vector (float64, ``N_TRUTH`` slots)."""
    return np.zeros(N_TRUTH, dtype=np.float64)
