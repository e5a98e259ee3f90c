"""Steering-angle sensor at the column, sampled at the 100 Hz frames.

Input: truth steering-wheel angle SWA [rad] (ISO 8855, positive to the left).
Output: swa_m = Q(SWA + n) [rad], n ~ N(0, sigma^2) white per sample, Q rounding to the
sensor's own ``resolution`` (0: none). That resolution is the sensor's, e.g. 0.1 deg of an
optical column sensor; the DBC LSB (0.001 rad) is applied by the codec at encode time, and
the two are not the same step (so the model never pre-quantizes to the DBC).
"""

from __future__ import annotations

import math

import numpy as np

from plant import truth as T
from plant.sensors import slots as S
from plant.sensors.config import SasConfig


class SteeringAngleSensor:
    """Writes ``SWA`` and ``SAS_QUALITY`` of a measurement vector."""

    def __init__(self, cfg: SasConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.sigma = cfg.sigma if cfg.enabled else 0.0  # [rad]
        self.resolution = cfg.resolution if cfg.enabled else 0.0  # [rad]

    def sample(self, truth: np.ndarray, out: np.ndarray) -> None:
        """Sample the steering-wheel angle from ``truth`` into ``out``."""
        v = truth[T.SWA]
        if self.sigma > 0.0:
            v += self.sigma * self.rng.standard_normal()
        if self.resolution > 0.0:
            v = self.resolution * math.floor(v / self.resolution + 0.5)
        out[S.SWA] = v
        out[S.SAS_QUALITY] = S.Q_OK
