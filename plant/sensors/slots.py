"""The measurement vector the sensor suite writes at every 100 Hz sample.

SI units, ISO 8855 (x forward, y left, z up; yaw rate and steering positive to the left).
A value that is not available is NaN; the codec sends NaN as the signal's invalid raw value.
Per-wheel quantities are four consecutive slots in the order FL, FR, RL, RR
(``plant.truth.WHEELS``). Quality codes are the DBC's (``*_QUALITY`` signals).
"""

from __future__ import annotations

import numpy as np

WS = 0  # [rad/s] 4 slots: ABS wheel speed, unsigned (a passive sensor sees no direction)
WS_QUALITY = 4  # [-] 4 slots: quality code of each wheel speed
AX = 8  # [m/s^2] accelerometer x (specific force: kinematic + gravity component)
AY = 9  # [m/s^2] accelerometer y
YAW_RATE = 10  # [rad/s] gyro z
IMU_QUALITY = 11  # [-]
SWA = 12  # [rad] steering-wheel angle
SAS_QUALITY = 13  # [-]
N_MEAS = 14

# Quality codes (DBC: 0 = OK, 1 = degraded, 2 = fault, 3 = not available)
Q_OK = 0
Q_DEGRADED = 1
Q_FAULT = 2
Q_NOT_AVAILABLE = 3


def new_measurement() -> np.ndarray:
    """A measurement vector (float64, ``N_MEAS`` slots), values NaN, qualities 'not available'."""
    m = np.full(N_MEAS, np.nan, dtype=np.float64)
    m[WS_QUALITY : WS_QUALITY + 4] = Q_NOT_AVAILABLE
    m[IMU_QUALITY] = Q_NOT_AVAILABLE
    m[SAS_QUALITY] = Q_NOT_AVAILABLE
    return m
