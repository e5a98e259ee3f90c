"""The paper's open-loop model "BO" (eq. 17, known torques) re-run from a run's data.

The paper compares its observer (UIO) with the open-loop two-track model driven by the
known wheel torques (BO) and with the reference vehicle (Callas; here the plant). The report
recomputes BO from the run itself:

    state at row 0     the truth of row 0 (Vx, Vy, r, psi, Fx_ij, Fy_ij at t_1), wheel speeds
                       from the ABS frames at t_1 (they carry the tire slip), T_ij = truth
    row i-1 -> row i   ``ecu.observer.open_loop_step`` over the 10 ms from t_i to t_(i+1) in
                       1 ms steps, torques held at the truth of t_i (row i-1), road-wheel
                       angles from the measured steering-wheel angle at t_i
                       (``steering_to_road_wheel``), loads (eq. 16) from the model's own
                       kinematic accelerations of the previous step (a model has no
                       accelerometer: as ``plant.models.twotrack``)
    integrator         RK4 (departure from the observer's Euler, as the two-track plant: the
                       free wheel/tire loop without the observer's correction is lightly
                       damped at low speed)
So row i of BO is the model's state at t_(i+1), the time the truth of row i refers to. The
vehicle parameters are the observer's (the run's ``summary.json`` names them).
"""

from __future__ import annotations

import numpy as np

from vecu.ecu import observer
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.params import P_INTEGRATOR
from vecu.tools.report.rundata import KEYS, WHEELS, RunData

RK4 = 1.0
SUBSTEPS = 10
DT = 0.001  # [s]


def _record(x, y, out: dict[str, np.ndarray], i: int) -> None:
    out["vx"][i], out["vy"][i], out["yaw_rate"][i] = x[S.VX], x[S.VY], x[S.R]
    out["yaw"][i], out["sideslip"][i] = x[S.PSI], y[S.SIDESLIP]
    for k, w in enumerate(WHEELS):
        out[f"torque_{w}"][i] = x[S.T + k]
        out[f"fx_{w}"][i] = x[S.FX + k]
        out[f"fy_{w}"][i] = x[S.FY + k]
        out[f"fz_{w}"][i] = y[S.FZ + k]


class OpenLoop:
    """BO run block by block (``run``): the state carries over from one block to the next,
    so the blocks of a run give the rows ``open_loop`` gives of the whole run."""

    def __init__(self, params: str = "cr_vehicle2") -> None:
        self.p = observer.load_params(params).to_array()
        self.p[P_INTEGRATOR] = RK4
        self.x, self.u, self.y = observer.new_state(), observer.new_input(), observer.new_output()
        self.torque = np.zeros(4)  # [N m] the truth of the row before the next one
        self.started = False

    def _start(self, data: RunData, out: dict[str, np.ndarray]) -> None:
        x, u, y, p, torque = self.x, self.u, self.y, self.p, self.torque
        n, tr = data.t.size, data.truth
        observer.observer_init(x, p, float(tr["vx"][0]))
        x[S.VX], x[S.VY] = tr["vx"][0], tr["vy"][0]
        x[S.R], x[S.PSI] = tr["yaw_rate"][0], tr["yaw"][0]
        for k, w in enumerate(WHEELS):
            x[S.FX + k], x[S.FY + k] = tr[f"fx_{w}"][0], tr[f"fy_{w}"][0]
            torque[k] = tr[f"torque_{w}"][0]
            ws = data.ws[min(1, n - 1), k]
            x[S.W + k] = ws if np.isfinite(ws) else x[S.W + k]
        swa = float(np.nan_to_num(data.swa[min(1, n - 1)], nan=0.0))
        observer.steering_to_road_wheel(swa, p, u)
        observer.open_loop_step(x, torque, u, p, 0.0, y)  # derived outputs of the initial state
        u[S.AX], u[S.AY] = y[S.AX_MODEL], y[S.AY_MODEL]
        _record(x, y, out, 0)
        self.started = True

    def run(self, data: RunData) -> dict[str, np.ndarray]:
        """BO of the rows of ``data`` (the next block of the run), keys ``rundata.KEYS``."""
        n = data.t.size
        out = {k: np.full(n, np.nan) for k in KEYS}
        if n == 0:
            return out
        x, u, y, p, torque = self.x, self.u, self.y, self.p, self.torque
        first = 0
        if not self.started:
            self._start(data, out)
            first = 1
        tr = data.truth
        swa = np.nan_to_num(data.swa, nan=0.0)
        for i in range(first, n):
            observer.steering_to_road_wheel(float(swa[i]), p, u)
            for _ in range(SUBSTEPS):
                observer.open_loop_step(x, torque, u, p, DT, y)
                u[S.AX], u[S.AY] = y[S.AX_MODEL], y[S.AY_MODEL]
            _record(x, y, out, i)
            for k, w in enumerate(WHEELS):
                torque[k] = tr[f"torque_{w}"][i]  # held over the step to the next row
        return out


def open_loop(data: RunData, params: str = "cr_vehicle2") -> dict[str, np.ndarray]:
    """BO series aligned with ``data.truth`` (keys ``rundata.KEYS``), of a whole run."""
    return OpenLoop(params).run(data)
