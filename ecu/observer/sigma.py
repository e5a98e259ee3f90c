"""The ekf's stated 1-sigma: its covariance calibrated against the errors it makes (issue 21).

The filter's covariance P is conservative by construction: its eight tire pseudo-measurements
per cycle are coloured, and their sigmas are inflated by hand to make up for it
(``ecu.observer.ekf_params``). Measured on the multi-body plant (training scenarios, vehicles
1 and 2, realistic sensors, cycles sent valid), ``|error| <= sqrt(P_jj)`` holds in 87-100 % of
cycles, not the 68 % a 1-sigma promises. What the ECU states (y[SIGMA_*]) is

    sigma_j = sqrt((A_c sqrt(P_jj))^2 + (B_c |Fx_k|)^2)

per class c (the speeds, the yaw rate, and per axle Fx, Fy, torque). A rescales the
covariance. B, for the lateral forces only, adds the error that comes with a longitudinal
force on the same wheel: the combined-slip coupling of the tire model and the load transfer
under braking and traction, which P (its tire sigmas are constant) does not carry (measured:
straight braking and accelerating runs, Fy near 0, Fy errors 100-160 N against 20-60 N in
steady turns). A relative term in |x_j| itself was tried and fitted to 0 (the errors do not
grow with the estimate). (A, B) are fitted by ``tools.bench.sigma_calibration --fit`` on the
TRAINING scenarios (68.3 % coverage over all cycles, and each run's as close to it as the
form allows); the same bench reports the coverage on TEST, which no fit saw
(docs/SIGMA.md).

The quality rules' SD limits (``ecu.runtime.quality``) stay on sqrt(P): they flag a filter
that lost information, which P says and the calibration does not change.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as S

# class: (A [-], B [-]) from `python -m vecu.tools.bench.sigma_calibration X.json --fit`
# (refitted with the tire model's camber of the axles' travel, which took much of what B had
# to cover at the front: FY_F's B 0.27 -> 0.15; FY_R keeps its (0.051, 0.26): the refit put
# its A at 0, a sigma of 0 N for a free-rolling rear wheel, and the old pair still covers
# 71 % of the training cycles and 70 % of the test's)
CONSTANTS: dict[str, tuple[float, float]] = {
    "VX": (0.406, 0.0),
    "VY": (0.601, 0.0),
    "R": (0.426, 0.0),
    "FX_F": (0.189, 0.0),
    "FX_R": (0.194, 0.0),
    "FY_F": (0.087, 0.15),
    "FY_R": (0.051, 0.26),
    "T_F": (0.113, 0.0),
    "T_R": (0.187, 0.0),
}
# classes with a coupling term B |Fx_k| (the others have B = 0)
COUPLED = frozenset({"FY_F", "FY_R"})
CLASSES = tuple(CONSTANTS)
_AB = np.array([CONSTANTS[c] for c in CLASSES], dtype=np.float64)  # frozen into the kernel
C_VX, C_VY, C_R, C_FX, C_FY, C_T = 0, 1, 2, 3, 5, 7  # C_FX + 0 front, + 1 rear, etc.


@kernel
def _stated(sd: float, coupled: float, c: int) -> float:
    a = _AB[c, 0] * sd
    b = _AB[c, 1] * coupled
    return math.sqrt(a * a + b * b)


@kernel
def stated_sigma(x, y) -> None:
    """y[SIGMA_*] from y[SD_*] and the estimated Fx in x (after the ekf's publish step)."""
    y[S.SIGMA_VX] = _stated(y[S.SD_VX], 0.0, C_VX)
    y[S.SIGMA_VY] = _stated(y[S.SD_VY], 0.0, C_VY)
    y[S.SIGMA_R] = _stated(y[S.SD_R], 0.0, C_R)
    for k in range(4):
        rear = 1 if k >= 2 else 0
        fx = abs(x[S.FX + k])
        y[S.SIGMA_FX + k] = _stated(y[S.SD_FX + k], 0.0, C_FX + rear)
        y[S.SIGMA_FY + k] = _stated(y[S.SD_FY + k], fx, C_FY + rear)
        y[S.SIGMA_T + k] = _stated(y[S.SD_T + k], 0.0, C_T + rear)
