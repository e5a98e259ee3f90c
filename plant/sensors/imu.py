"""Body IMU: two accelerometers (x, y) and the yaw-rate gyro, sampled at the 100 Hz frames.

Input (truth, ISO 8855): kinematic accelerations ax, ay [m/s^2] of the centre of gravity in
the yaw-aligned horizontal frame (no gravity), yaw rate r = d(psi)/dt [rad/s], roll phi [rad]
(positive right side down) and pitch theta [rad] (positive nose down) of the sprung mass.

Output (measurement): what a body-fixed sensor reads,
    ax_m = cos(theta) ax - sin(theta) g                                   + b_ax + n_ax
    ay_m = cos(phi) ay + sin(phi) (sin(theta) ax + cos(theta) g)          + b_ay + n_ay
    r_m  = cos(phi) cos(theta) r                                          + b_r  + n_r
with g = 9.80665 m/s^2. Derivation: the body axes are R = Ry(theta) Rx(phi) (ISO yaw-pitch-roll
order); an accelerometer measures the specific force f = a - g_vec = (ax, ay, +g) in the
horizontal frame; the body reads R^T f. Signs, checked by hand:
  * nose down (theta > 0, e.g. parked downhill or braking dive): the brakes/road hold the
    car back, so ax_m = -g sin(theta) < 0; the gravity component ADDS to a braking reading.
    (Hence it is "- g sin(theta)" for ISO pitch, not "+": with an SAE/nose-up pitch it is +.)
  * right side down (phi > 0, the body roll in a left turn, ay > 0): ay_m = ay + g sin(phi),
    the roll component adds to the cornering reading.
The gyro tilt (cos phi cos theta) is the projection of the yaw rate onto the tilted body z
axis; roll and pitch rates are not in the truth vector and are neglected (second order).
Biases b are drawn once from N(0, bias_sigma^2) with the seed; n is white, N(0, sigma^2) per
sample. No pre-quantization: the codec rounds to the DBC LSB at encode time.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.config import ImuConfig

G = 9.80665  # [m/s^2] standard gravity


@kernel
def imu_sample(truth, bias, sigma, n, noisy, gravity, out) -> None:
    """The IMU's reading of ``truth`` into ``out`` (module docstring); ``n`` (3,) holds the
    sample's standard normal draws when ``noisy`` (scaled by ``sigma`` in place), else 0."""
    ax = truth[T.AX]
    ay = truth[T.AY]
    r = truth[T.YAW_RATE]
    if gravity:
        st, ct = math.sin(truth[T.PITCH]), math.cos(truth[T.PITCH])
        sp, cp = math.sin(truth[T.ROLL]), math.cos(truth[T.ROLL])
        ax, ay, r = ct * ax - st * G, cp * ay + sp * (st * ax + ct * G), cp * ct * r
    if noisy:
        for i in range(3):
            n[i] *= sigma[i]
    out[S.AX] = ax + bias[0] + n[0]
    out[S.AY] = ay + bias[1] + n[1]
    out[S.YAW_RATE] = r + bias[2] + n[2]
    out[S.IMU_QUALITY] = S.Q_OK


class Imu:
    """Writes ``AX``, ``AY``, ``YAW_RATE`` and ``IMU_QUALITY`` of a measurement vector."""

    def __init__(self, cfg: ImuConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        on = cfg.enabled
        # [m/s^2, m/s^2, rad/s] constant biases (drawn even when off so the seed streams of
        # the other sensors do not depend on this switch)
        draw = rng.standard_normal(3)
        self.bias = np.zeros(3)
        if on:
            self.bias[:] = draw * (cfg.bias_sigma_ax, cfg.bias_sigma_ay, cfg.bias_sigma_yaw_rate)
            self.bias += (cfg.offset_ax, cfg.offset_ay, cfg.offset_yaw_rate)
        self.sigma = np.array(
            (cfg.sigma_ax, cfg.sigma_ay, cfg.sigma_yaw_rate) if on else (0.0, 0.0, 0.0)
        )
        self._noisy = bool(on and np.any(self.sigma > 0.0))
        self._gravity = bool(on and cfg.gravity)
        self.noise = np.zeros(3)  # the sample's draws (0 when not noisy)

    def draw(self) -> None:
        """The sample's random draws (3 standard normals into ``noise``) when noisy."""
        if self._noisy:
            self.rng.standard_normal(out=self.noise)

    def kernel_args(self) -> tuple:
        """The arguments of ``imu_sample`` after ``truth`` and before ``out``."""
        return self.bias, self.sigma, self.noise, self._noisy, self._gravity

    def sample(self, truth: np.ndarray, out: np.ndarray) -> None:
        """Sample the IMU from ``truth`` into the measurement vector ``out``."""
        self.draw()
        imu_sample(truth, *self.kernel_args(), out)
