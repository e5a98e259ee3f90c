"""The slip each wheel should show for the measured ax: the wheels' checks' expectation.

Used by ``integrity.check_wheels`` (the axles' consistency and the front/rear check) and the
sensors' cross-checks. Each axle takes its share of M ax (the vehicle file's brake balance or
drive split, else 0.6 front braking and 0.5 driving), split equally left and right; a wheel's
slip is its Fx over its longitudinal slip stiffness times its quasi-static load (eq. 16).
"""

from __future__ import annotations

from common.jit import kernel
from ecu.observer import slots as ob
from ecu.observer.ekf_params import P_K_BBAL, P_K_DSPLIT, P_K_PRESENT, P_KT_STIFF_X
from ecu.observer.model import wheel_load
from ecu.observer.params import P_C1, P_C2, P_C3, P_H, P_LF, P_LR, P_M


@kernel
def slip_stiffness(p, k: int) -> float:
    """Longitudinal slip stiffness per unit load [1/unit slip] of the vehicle's tire model."""
    if p[P_K_PRESENT] == 1.0:
        return p[P_KT_STIFF_X]
    return p[P_C1 + k] * p[P_C2 + k] - p[P_C3 + k]


@kernel
def expected_slips(u, p, out) -> float:
    """Slip of each wheel if the axle's share of M ax is split equally left and right.

    Returns the smallest wheel load as a share of its static load (quasi-static, eq. 16).
    """
    ax = u[ob.AX]
    if p[P_K_PRESENT] == 1.0:
        front = p[P_K_BBAL] if ax < 0.0 else p[P_K_DSPLIT]
    else:
        front = 0.6 if ax < 0.0 else 0.5
    share_f = p[P_LR] / (p[P_LF] + p[P_LR])
    least = 1.0
    for k in range(4):
        share = front if k < 2 else 1.0 - front
        fx = 0.5 * share * p[P_M] * ax
        fz = wheel_load(p, k, ax, u[ob.AY], share_f, p[P_H])
        fz0 = wheel_load(p, k, 0.0, 0.0, share_f, p[P_H])
        least = min(least, fz / fz0)
        stiff = slip_stiffness(p, k) * fz
        out[k] = fx / stiff if stiff > 1.0 else 0.0
    return least
