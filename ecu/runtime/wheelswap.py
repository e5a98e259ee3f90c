"""Two wheels of one side swapped (a mapping's or a harness's mistake): both axles pending.

Part of the wheels' checks (``integrity.check_wheels``), every mode, after the axles'
left/right consistency. With FL and RL swapped the front axle's left wheel reads the rear
left's speed and the rear axle's the front left's: each axle's left/right residual d
(``integrity``: the slip-corrected speeds and the turn's 2 E r cos(delta), over v) moves by the
left side's front/rear difference, the front axle's one way and the rear axle's the other.
No single wheel's fault does that (it moves one axle), nor a common or an axle's scale (one
axle, or neither), nor the gyro (both axles the same way, ``integrity``'s vote). So while both
axles' mild-driving residuals (G_CONS_MILD_TAU, ``I_CONS_M``) have opposite signs and the
smaller of them is beyond SWAP_PENDING, both axles are pending (``pending``: PEND_AXLE of each:
Vx, Vy, the sideslip, every Fx and torque DEGRADED), no wheel being flagged and no axle
out. A pending, not a
verdict: the swap cannot be told from two wheels off by opposite scales, and the side is
not known (FR and RR swapped read the same with the signs turned).
The swap matters where the front/rear difference it carries is large, in a braking or an
acceleration, which is where the residuals show it (mild driving, at most 1 m/s^2 of ax:
the brake balance's slip difference), and it is harmless where they do not (the swapped
wheels read the same speed). The mild residual holds its value outside mild driving, so a
swap seen before a braking keeps the axles pending through it.
Measured (multi-body plant, realistic sensors, seed 0, the ten shipped scenarios; the smaller
of the two opposite residuals): fault-free at most 0.128 % (a double lane change, vehicle 2;
vehicle 3 at most 0.11 %), FL and RL swapped from 2 s 0.17-0.43 % on the runs where it moved
the estimates (a braking or acceleration in a turn, vehicles 1 and 2), 0.05-0.07 % in a sine
with dwell (no speed change: harmless there).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.runtime.integrity_slots import I_CONS_M
from vecu.ecu.runtime.pending import PEND_AXLE
from vecu.ecu.runtime.slots import C_AXLE_FLAG, C_INCONSISTENT, C_PENDING

SWAP_PENDING = 0.0015  # [-] of v: the smaller of the axles' opposite mild residuals (module
# docstring: fault-free at most 0.128 %)


@kernel
def swapped_pair(x, c, g: int) -> bool:
    """Both axles pending (PEND_AXLE of each) while their mild residuals say two wheels of
    one side are swapped (module docstring); whether they do."""
    for k in range(4):
        if c[C_INCONSISTENT + k] != 0:
            return False
    if c[C_AXLE_FLAG] != 0 or c[C_AXLE_FLAG + 1] != 0:
        return False
    d_f = x[g + I_CONS_M]
    d_r = x[g + I_CONS_M + 1]
    if d_f * d_r < 0.0 and min(abs(d_f), abs(d_r)) > SWAP_PENDING:
        c[C_PENDING] |= PEND_AXLE | (PEND_AXLE << 1)
        return True
    return False
