"""The two-track model's plant steps, many per call (``plant.fused``).

``run_twotrack`` is ``Simulation.step`` ``n`` times over, as ``plant.fused.mb.run_mb``, with the
two-track model's step kernel (``plant.models.twotrack._plant_step``, the arguments
``TwoTrackModel.step`` gives it); a step that leaves the model's envelope is undone (``q``,
``fb`` as before it) and the steps done are returned.
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.plant.fused.control import control_step, restore, save
from vecu.plant.models import twotrack_eqs as E
from vecu.plant.models.twotrack import N_FB, TwoTrackModel, _plant_step
from vecu.plant.sensors.suite import suite_step

SNAP_ROWS = 2  # q, fb
SNAP_LEN = max(E.N_Q, N_FB)


@kernel
def run_twotrack(n, t_ns, dt_ns, dt, dp, seg, pts, ds, w_front, w_rear, ap, ast, delta, drive,
                 brake, q, work, fb, veh, wh, truth, snap, hook, s_truth, t_step, edge, phi,
                 omega_prev, j_next, ring, head, count, bounds, t_abs, res_ns) -> int:  # fmt: skip
    """``n`` plant steps from ``t_ns``; returns the steps done (< n: the next one failed)."""
    for i in range(n):
        swa = control_step(t_ns * 1e-9, truth, dt, dp, seg, pts, ds, w_front, w_rear, ap, ast,
                           delta, drive, brake)  # fmt: skip
        save(snap, 0, q)
        save(snap, 1, fb)
        if not _plant_step(q, work, fb, veh, wh, drive, brake, delta, swa, dt, truth):
            restore(snap, 0, q)
            restore(snap, 1, fb)
            return i
        t_ns += dt_ns
        if hook:
            suite_step(truth, t_ns, s_truth, t_step, edge, phi, omega_prev, j_next, ring, head,
                       count, bounds, t_abs, res_ns)  # fmt: skip
    return n


def model_args(model: TwoTrackModel) -> tuple:
    """The model's arguments of ``run_twotrack`` (``q`` .. ``snap``), as its ``step`` passes."""
    m = model
    snap = np.zeros((SNAP_ROWS, SNAP_LEN))
    return m.q, m._work, m.fb, m.veh, m.wh, m.truth, snap
