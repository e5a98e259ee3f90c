"""The compiled multi-body model's plant steps, many per call (``plant.fused``).

``run_mb`` is ``Simulation.step`` ``n`` times over: ``control_step``, the model's own step kernel
(``plant.models.mb_compiled._plant_step``, with the arguments ``CompiledMultibodyModel.step``
gives it), ``t_ns += dt_ns``, and with ``hook`` the sensor suite's step hook
(``plant.sensors.suite.suite_step``). A step whose status is not ``STEP_OK`` is undone (the
model's state rows as they were before it: ``x``, ``f0``, ``w``, ``fb``) and the count of the
steps done is returned, so that the Python path runs that step again and raises the model's
own error.
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.plant.fused.control import control_step, restore, save
from vecu.plant.models import mb_eqs as E
from vecu.plant.models.mb_compiled import N_FB, STEP_OK, CompiledMultibodyModel, _plant_step
from vecu.plant.sensors.suite import suite_step

SNAP_ROWS = 4  # x, f0, w, fb
SNAP_LEN = max(E.N_X, E.N_W, N_FB)


@kernel
def run_mb(n, t_ns, dt_ns, dt, dp, seg, pts, ds, w_front, w_rear, ap, ast, delta, drive, brake,
           x, f0, p, w, work, fb, f_rr, truth, snap, hook, s_truth, t_step, edge, phi,
           omega_prev, j_next, ring, head, count, bounds, t_abs, res_ns) -> int:  # fmt: skip
    """``n`` plant steps from ``t_ns``; returns the steps done (< n: the next one failed)."""
    for i in range(n):
        swa = control_step(t_ns * 1e-9, truth, dt, dp, seg, pts, ds, w_front, w_rear, ap, ast,
                           delta, drive, brake)  # fmt: skip
        save(snap, 0, x)
        save(snap, 1, f0)
        save(snap, 2, w)
        save(snap, 3, fb)
        status = _plant_step(x, f0, p, w, work, fb, drive, brake, delta, swa, dt, f_rr, truth)
        if status != STEP_OK:
            restore(snap, 0, x)
            restore(snap, 1, f0)
            restore(snap, 2, w)
            restore(snap, 3, fb)
            return i
        t_ns += dt_ns
        if hook:
            suite_step(truth, t_ns, s_truth, t_step, edge, phi, omega_prev, j_next, ring, head,
                       count, bounds, t_abs, res_ns)  # fmt: skip
    return n


def model_args(model: CompiledMultibodyModel) -> tuple:
    """The model's arguments of ``run_mb`` (``x`` .. ``snap``), as its ``step`` passes them."""
    m = model
    snap = np.zeros((SNAP_ROWS, SNAP_LEN))
    return m.x, m._f0, m.params, m._w, m._work, m._fb, m.f_rr, m.truth, snap
