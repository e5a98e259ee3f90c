"""What every compiled plant step does around its vehicle model: the controls and the hook.

``control_step`` is ``Simulation.step``'s steps 1-2 in one kernel: the driver's demands from the
truth at ``t`` (``plant.driver.driver_update``), the driven wheels' mean speed, the actuators'
command (``plant.actuators.actuator_update``). ``save``/``restore`` keep a model's state rows
across a step that may fail (``plant.fused``: the failing step is run again by the Python
path, which raises the model's own error). ``NO_HOOK`` stands for the step hook of a plant
without a sensor suite (the same argument types as ``SensorSuite.step_hook``).
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.actuators import AS_SWA, actuator_update
from vecu.plant.driver import DS_DRIVE, DS_PEDAL, DS_SWA, driver_update


@kernel
def control_step(t, truth, dt, dp, seg, pts, ds, w_front, w_rear, ap, ast, delta, drive,
                 brake) -> float:  # fmt: skip
    """Driver and actuators for the step that starts at ``t`` [s]: the command's ``delta``,
    ``drive``, ``brake`` written; returns its steering-wheel angle [rad]."""
    driver_update(dp, seg, pts, ds, t, truth, dt)
    w = truth[T.OMEGA : T.OMEGA + 4]
    omega_driven = w_front * (w[0] + w[1]) + w_rear * (w[2] + w[3])
    actuator_update(ap, ast, ds[DS_SWA], ds[DS_DRIVE], ds[DS_PEDAL], omega_driven, delta, drive,
                    brake)  # fmt: skip
    return ast[AS_SWA]


@kernel
def save(snap, row, v) -> None:
    """``snap[row, :len(v)] = v``."""
    for i in range(v.shape[0]):
        snap[row, i] = v[i]


@kernel
def restore(snap, row, v) -> None:
    """``v[:] = snap[row, :len(v)]``."""
    for i in range(v.shape[0]):
        v[i] = snap[row, i]


def no_hook() -> tuple:
    """Arguments of ``suite_step`` after ``t_ns`` for a plant without a suite (never run)."""
    i1 = np.full(1, -1, dtype=np.int64)
    i4 = np.zeros(4, dtype=np.int64)
    ring, bounds = np.zeros((4, 1), dtype=np.int64), np.zeros((4, 1))
    return (T.new_truth(), i1.copy(), False, np.zeros(4), np.zeros(4), i4, ring, i4.copy(),
            i4.copy(), bounds, i1.copy(), 1)  # fmt: skip
