"""ax against the wheels' dv/dt: part of the sensors' cross-checks (``crosscheck``, its
docstring's ax entry), on the held inputs u of the cycle.

The residual ax - dv/dt (the wheels' median's dv/dt, low-passed) is judged against
G_AX_LIMIT + 0.3 min(|ax|, |dv/dt| + G_AX_LIMIT), the limit low-passed like the residual;
a step of it keeps the check pending (``steps``); an ax the wheels' consistency named
(``integrity``: I_AX_WHEELS) stays out until a speed change shows it within AX_WHEELS_CLEAR
of dv/dt; ax and dv/dt of opposite signs hold u's ax := dv/dt from the first cycle
(C_HELD, HELD_AX) and name ax after AX_OPPOSITE_CYCLES.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.integrity_slots import (
    I_AX_LIM,
    I_AX_OPPOSITE,
    I_AX_WHEELS,
    I_AXR,
    I_GYRO_OFS,
)
from vecu.ecu.runtime.pending import PEND_AX, mark
from vecu.ecu.runtime.residual import judge, lowpass, share
from vecu.ecu.runtime.slots import C_HELD, G_AX_LIMIT
from vecu.ecu.runtime.steps import HELD_AX, SEED_AX, seed_residual, step_pending, step_seen

# ax (less the offset the straight-driving monitor sees: a grade it learnt) and the wheels'
# dv/dt of opposite signs, both beyond AX_OPPOSITE_MIN and apart by more than
# AX_OPPOSITE_DIFF: measured fault-free (every cycle of accel_then_brake, vehicles 1 and 2, and
# sine with dwell, vehicle 2), never; at 0.35 and 0.8, 5 cycles of the sine with dwell. A
# braking up a grade of ~10 % the monitor has not learnt yet reads so too (held, DEGRADED).
AX_OPPOSITE_MIN = 0.4  # [m/s^2]
AX_OPPOSITE_DIFF = 0.8  # [m/s^2]
AX_OPPOSITE_CYCLES = 10  # [cycles]
EVIDENCE_AX = 1.0  # [m/s^2] |dv/dt| that shows the same for ax: a speed change
AX_WHEELS_CLEAR = 0.3  # [m/s^2] ax - dv/dt less the learnt offset that clears an ax the
# wheels' consistency named (its own limit's half, 0.75-1 m/s^2, let a 1 m/s^2 offset back in)


@kernel
def check_ax(u, x, c, cfg, g: int, a: float, seed: int, dvdt: float, ax_bad: bool) -> bool:
    """One cycle of the module docstring's check: whether ax is bad (``ax_bad``: it was, the
    previous cycle); u's ax held at ``dvdt`` [m/s^2] while ax and dv/dt disagree in sign.
    ``a``: the cross-checks' low-pass step (DT / G_X_TAU), ``seed``: ``steps.hold_steps``'
    seeds of this cycle."""
    lim_ax = cfg[G_AX_LIMIT] + 0.3 * min(abs(u[ob.AX]), abs(dvdt) + cfg[G_AX_LIMIT])
    # the residual is low-passed, its limit too (the bound of a low-passed error within its
    # limit): a braking's allowance fades at the residual's pace, not in a cycle (measured:
    # a 0.9 g stop, vehicle 1, released: the wheels' slips recovered, dv/dt led ax by
    # 3 m/s^2 for 0.1 s while the limit fell to its floor, and ax was named for 0.65 s)
    lim_ax = max(lim_ax, lowpass(x, g + I_AX_LIM, lim_ax, a))
    step_seen(x, 1, g + I_AXR, True, 0.0)
    if seed & SEED_AX:
        seed_residual(x, g + I_AXR, u[ob.AX] - dvdt)
    ax_bad = judge(x, g + I_AXR, u[ob.AX] - dvdt, a, lim_ax, ax_bad, abs(dvdt) > EVIDENCE_AX)
    if not ax_bad:
        mark(c, PEND_AX, share(x, g + I_AXR, lim_ax))
    step_pending(x, c, 1, g + I_AXR, ax_bad, True, True, PEND_AX)
    if x[g + I_AX_WHEELS] != 0.0:  # named by the wheels' consistency (``integrity``): out
        # until a speed change shows ax, less the offset learnt straight, on dv/dt
        ofs_ax = x[g + I_AXR] - x[g + I_GYRO_OFS + 2]
        if abs(dvdt) > EVIDENCE_AX and abs(ofs_ax) < AX_WHEELS_CLEAR:
            x[g + I_AX_WHEELS] = 0.0
        ax_bad = ax_bad or x[g + I_AX_WHEELS] != 0.0
    # the wheels slowing down while ax reads a push (or the other way round): ax is held
    # out (u's ax := dv/dt, the estimates DEGRADED) from the first cycle; lasting, it is
    # named (module docstring). The residual's low-pass took 0.13 s at a brake onset,
    # while the ekf's Fx followed the flipped ax by ~1000 N.
    ax_c = u[ob.AX] - x[g + I_GYRO_OFS + 2]  # less the ax offset (and grade) monitored
    opposite = (
        ax_c * dvdt < 0.0
        and min(abs(ax_c), abs(dvdt)) > AX_OPPOSITE_MIN
        and abs(ax_c - dvdt) > AX_OPPOSITE_DIFF
    )
    x[g + I_AX_OPPOSITE] = x[g + I_AX_OPPOSITE] + 1.0 if opposite else 0.0
    ax_bad = ax_bad or x[g + I_AX_OPPOSITE] >= AX_OPPOSITE_CYCLES
    if opposite and not ax_bad:
        u[ob.AX] = dvdt
        c[C_HELD] |= HELD_AX
    return ax_bad
