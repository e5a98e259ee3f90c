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

from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.config import SasConfig


@kernel
def sas_sample(truth, sigma, resolution, noise, out) -> None:
    """The sensor's reading of ``truth`` into ``out``; ``noise`` (1,): the sample's standard
    normal draw (read only when ``sigma > 0``)."""
    v = truth[T.SWA]
    if sigma > 0.0:
        v += sigma * noise[0]
    if resolution > 0.0:
        v = resolution * math.floor(v / resolution + 0.5)
    out[S.SWA] = v
    out[S.SAS_QUALITY] = S.Q_OK


class SteeringAngleSensor:
    """Writes ``SWA`` and ``SAS_QUALITY`` of a measurement vector."""

    def __init__(self, cfg: SasConfig, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.sigma = cfg.sigma if cfg.enabled else 0.0  # [rad]
        self.resolution = cfg.resolution if cfg.enabled else 0.0  # [rad]
        self.noise = np.zeros(1)  # the sample's draw

    def draw(self) -> None:
        """The sample's random draw (one standard normal into ``noise``) when noisy."""
        if self.sigma > 0.0:
            self.noise[0] = self.rng.standard_normal()

    def kernel_args(self) -> tuple:
        """The arguments of ``sas_sample`` after ``truth`` and before ``out``."""
        return self.sigma, self.resolution, self.noise

    def sample(self, truth: np.ndarray, out: np.ndarray) -> None:
        """Sample the steering-wheel angle from ``truth`` into ``out``."""
        self.draw()
        sas_sample(truth, *self.kernel_args(), out)
