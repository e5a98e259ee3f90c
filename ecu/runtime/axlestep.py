"""A step of one axle's scale: both its wheels stepped together, pending until judged.

Part of the wheels' integrity monitor (``integrity.check_wheels``, before the axles' front/rear
check, on the wheel speeds as received). Between an axle's new wheel frames (at most STEP_SPAN
cycles apart), both its wheels' speeds w R moved the same way, beyond what the car's own
acceleration moved them, by more than AXLE_STEP of v plus |ax| DT (a frame's phase), out of a
quiet frame before (its wheels within QUIET of that: a wheel locking or spinning up ramps over
several cycles, a source that switched steps in one; not the first frame after an outage,
``integrity.reprime``), while the other axle did not step with it (that is the common scale's
step, ``speedscale.scale_step``). No car makes that: an axle's wheel-speed source or its tire
size changed under the ECU. The front/rear check (``frontrear``) names such an axle within a few
cycles in mild driving, but judges nothing in a hard braking or a manoeuvre (its slips' model
does not hold there), and the ekf took the step into Vx, that axle's Fx and torques at once
(measured, the rear axle 3 % fast from 2 s, ekf: a sine with dwell, named after 1.16 s; a hard
braking, 0.77 s; Vx up to 8.5x, the torques 8.3x the fault-free run's, sent VALID). So both
axles are pending from the step (``pending``: PEND_AXLE for each; Vx, Vy, the sideslip,
every Fx and torque
DEGRADED, no flag: the filter shares the step between the axles; measured, the rear axle's 3 %
step in a hard braking moved the front Fx 950 N and its torques 330 N m while only the rear was
pending) until it is named (an axle flag, XF_AXLES or a wheel of it INCONSISTENT: their
qualities take over), the wheels step back by most of it, or the front/rear check saw
EXPLAIN_MILD of mild driving with its slow residual within half its limit (the axles agree).
Measured (multi-body plant, realistic sensors, seed 0, v > 5 m/s): fault-free, one axle's step
reached at most 0.71 of its limit (the nine shipped scenarios x vehicles 1 and 2; near a stop),
not beyond it on vehicle 3 (realistic seed 0, offsets seeds 1-3; its rear axle locks in a braking,
which the quiet frame and the outage rules keep apart); the rear axle's 3 % step read 1.75-2.0x
it. Float states in ``x[X_INTEG + I_AS_*]`` (``integrity_slots``).
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.crosscheck import XF_AXLES
from vecu.ecu.runtime.integrity_slots import (
    I_AS_AGE,
    I_AS_LAST,
    I_AS_PREV,
    I_AS_STEP,
    I_FR,
    I_MILD_T,
)
from vecu.ecu.runtime.pending import PEND_AXLE
from vecu.ecu.runtime.residual import DT
from vecu.ecu.runtime.slots import (
    C_AGE,
    C_AXLE_FLAG,
    C_INCONSISTENT,
    C_PENDING,
    C_STEPS_PENDING,
    C_XFLAGS,
    G_CONS_VMIN,
    G_FR_LIMIT,
    G_FR_TAU,
    IN_WSF,
)
from vecu.ecu.runtime.speedscale import (
    COMMON_STEP,
    QUIET,
    STEP_BACK,
    STEP_SPAN,
    frame_change,
)

AXLE_STEP = COMMON_STEP  # [-] of v: both wheels of an axle beyond it (fault-free at most 0.71)
EXPLAIN_MILD = 2.0  # [G_FR_TAU] mild driving the front/rear check's slow residual has had


@kernel
def _axle(u, x, p, c, cfg, axle: int, moving: bool, v: float) -> tuple[float, bool]:
    """The axle's change since its last frame, both wheels the same way, of v (0: none, or no
    new frame of it), its speeds taken; and whether that is a step (beyond AXLE_STEP out of
    a quiet frame)."""
    g = ob.X_INTEG
    age = x[g + I_AS_AGE + axle]
    if c[C_AGE + IN_WSF + axle] != 0:  # no new frame of this axle: later
        if age > 0.0:
            x[g + I_AS_AGE + axle] = age + 1.0
        return 0.0, False
    both, largest = frame_change(u, x, p, 2 * axle, 2, g + I_AS_PREV, age)  # (the same way)
    x[g + I_AS_AGE + axle] = 1.0 if moving else 0.0
    before = x[g + I_AS_LAST + axle]
    x[g + I_AS_LAST + axle] = largest
    if not (0.0 < age <= STEP_SPAN and moving and v > cfg[G_CONS_VMIN]):
        return 0.0, False
    limit = AXLE_STEP * v + abs(u[ob.AX]) * DT
    return both / v, abs(both) > limit and before < QUIET * limit  # (a lock ramps: not quiet)


@kernel
def axle_step(u, x, p, c, cfg, moving: bool, v: float) -> None:
    """Each axle's step (module docstring): both axles pending (PEND_AXLE) from it until it is
    named, steps back, or the front/rear check's mild driving shows the axles agree."""
    g = ob.X_INTEG
    d_f, step_f = _axle(u, x, p, c, cfg, 0, moving, v)
    d_r, step_r = _axle(u, x, p, c, cfg, 1, moving, v)
    if step_f and step_r and d_f * d_r > 0.0:  # both the same way: the common scale's
        step_f, step_r = False, False  # (``speedscale``)
    agree = (
        x[g + I_MILD_T] >= EXPLAIN_MILD * cfg[G_FR_TAU] and abs(x[g + I_FR]) < 0.5 * cfg[G_FR_LIMIT]
    )
    for axle in range(2):
        now = d_f if axle == 0 else d_r
        stepped = step_f if axle == 0 else step_r
        step = x[g + I_AS_STEP + axle]
        named = (
            c[C_AXLE_FLAG + axle] > 0
            or (c[C_XFLAGS] & XF_AXLES) != 0
            or c[C_INCONSISTENT + 2 * axle] + c[C_INCONSISTENT + 2 * axle + 1] > 0
        )
        if step != 0.0 and now * step < 0.0 and abs(now) > STEP_BACK * abs(step):
            step = 0.0  # stepped back: it went
        elif stepped and not named:
            if step == 0.0:
                c[C_STEPS_PENDING] += 1
            step = now
        if named or (agree and not stepped):
            step = 0.0
        x[g + I_AS_STEP + axle] = step
        if step != 0.0:  # both axles: the filter couples them (module docstring)
            c[C_PENDING] |= PEND_AXLE | PEND_AXLE << 1
