"""What one ECU sent in each cycle of an embedded run and the plant's truth, scored one way.

``EstimateRecorder`` (used by ``tools.rig.embedded.EmbeddedRun``): the estimates read from the
ECU's output values after each cycle, the truth of the cycle's instant, the quality codes,
the decoded inputs and the ekf's stated 1-sigma (``ecu.observer.sigma``; NaN in the other
modes), all into arrays preallocated for the run.
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.observer import MODE_NAMES
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import iomap as io
from vecu.ecu.runtime import slots as rs
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.plant import truth as T
from vecu.tools.rig.metrics import paper_metrics

ALIGN_CYCLES = 1

# estimate name (plant.truth.NAMES style) -> (output message, signal)
ESTIMATES: dict[str, tuple[str, str]] = {
    "vx": ("EST_VEHICLE_SPEED", "VX"),
    "vy": ("EST_VEHICLE_SPEED", "VY"),
    "yaw_rate": ("EST_VEHICLE_SPEED", "YAW_RATE"),
    "sideslip": ("EST_VEHICLE_ANGLES", "SIDESLIP"),
    **{
        f"{q}_{w}": (msg, f"{sig}_{w}")
        for q, msg, sig in (
            ("torque", "EST_WHEEL_TORQUE", "T"),
            ("fx", "EST_TIRE_FX", "FX"),
            ("fy", "EST_TIRE_FY", "FY"),
            ("fz", "EST_TIRE_FZ", "FZ"),
        )
        for w in T.WHEELS
    },
}
SCORED_TRUTH = (
    "vx",
    "vy",
    "yaw_rate",
    "yaw",
    "sideslip",
    *[f"{q}_{w}" for q in ("torque", "fx", "fy", "fz") for w in T.WHEELS],
)


# estimate name -> the y slot of its stated 1-sigma (ekf mode)
SIGMAS: dict[str, int] = {
    "vx": ob.SIGMA_VX,
    "vy": ob.SIGMA_VY,
    "yaw_rate": ob.SIGMA_R,
    **{
        f"{q}_{w}": slot + k
        for q, slot in (("fx", ob.SIGMA_FX), ("fy", ob.SIGMA_FY), ("torque", ob.SIGMA_T))
        for k, w in enumerate(T.WHEELS)
    },
}


def sigma_slots(ecu: ObserverEcu) -> np.ndarray | None:
    """The y slots of ``SIGMAS`` where the ECU states a 1-sigma (ekf mode), else None."""
    if MODE_NAMES[ecu.mode] != "ekf":
        return None
    return np.array(list(SIGMAS.values()), dtype=np.intp)


# ECU_DIAG's sensor reasons, the columns of ``RunResult.diag`` (codes as sent: WS_FAULT_* and
# GYRO_FAULT 0 OK, 1 SPIKE, 2 INCONSISTENT, 3 FRONT_REAR / YAW_LOST; the others 0/1)
DIAG_NAMES: tuple[str, ...] = (
    *[f"WS_FAULT_{w}" for w in io.WHEELS],
    "GYRO_OFFSET_RANGE",
    "AY_OFFSET_RANGE",
    "AX_OFFSET_RANGE",
    "GYRO_FAULT",
    "ACCEL_FAULT",
    "STEER_FAULT",
)
_DIAG_IOMAP = (
    *[io.O_WS_FAULT + k for k in range(4)],
    *[io.O_OFS_FLAG + k for k in range(3)],
    io.O_GYRO_FAULT,
    io.O_ACCEL_FAULT,
    io.O_STEER_FAULT,
)
# the codes recorded per cycle: the 21 qualities (iomap.QUALITY_ORDER), SENSOR_FAULT, DIAG_NAMES
_N_CODES = io.N_QUALITY + 1 + len(DIAG_NAMES)


class EstimateRecorder:
    """What one ECU sent in each cycle, and the plant's truth, scored the one way (SPEC 5).

    ``record(k, t_ns, truth)`` after the ECU's cycle k; ``result(n)`` aligns the estimates with
    the truth ``ALIGN_CYCLES`` later, keeps the cycles whose dependent estimates were sent
    valid, scores the yaw angle from the first of them (an open-loop integral, erratum 8, as
    the paper's figure does) and returns ``(t, truth, est, valid, metrics)``. ``codes(n)``:
    the per-estimate quality codes, SENSOR_FAULT and the ECU_DIAG reasons sent in each cycle,
    aligned like the estimates (``RunResult.quality``, ``sensor_fault``, ``diag``).
    """

    def __init__(self, ecu: ObserverEcu, n: int) -> None:
        self.ecu = ecu
        self.t = np.zeros(n)
        self.truth = np.zeros((n, T.N_TRUTH))
        self.slots = np.array([ecu.outputs.signal_slot(*ESTIMATES[k]) for k in ESTIMATES])
        self.est = np.zeros((n, len(ESTIMATES)))
        self.yaw = np.zeros(n)
        self.valid = np.zeros(n, dtype=np.int8)
        self.yaw_slots = (
            ecu.outputs.signal_slot("EST_VEHICLE_ANGLES", "YAW_ANGLE"),
            ecu.outputs.signal_slot("EST_VEHICLE_ANGLES", "YAW_TURNS"),
        )
        # value slots of the codes, gathered into one preallocated buffer each cycle
        io_map = ecu.io
        self.code_slots = np.array(
            [*io_map[io.O_Q : io.O_Q + io.N_QUALITY], io_map[io.O_SENSOR_FAULT]]
            + [io_map[i] for i in _DIAG_IOMAP],
            dtype=np.intp,
        )
        self._code_buf = np.zeros(_N_CODES)
        self.codes_sent = np.zeros((n, _N_CODES), dtype=np.int8)
        # the inputs as the ECU decoded them (tools.replay.consistency.INPUTS)
        self.input_slots = np.array([*io_map[io.I_WS : io.I_WS + 4], io_map[io.I_AX],
                                     io_map[io.I_AY], io_map[io.I_YAW]], np.intp)  # fmt: skip
        self.inputs = np.full((n, self.input_slots.size), np.nan)
        self.sigma_slots = sigma_slots(ecu)
        self.sigma = np.full((n, len(SIGMAS)), np.nan)

    def record(self, k: int, t_ns: int, truth: np.ndarray) -> None:
        vals = self.ecu.outputs.values
        self.t[k] = t_ns * 1e-9
        self.truth[k] = truth
        self.est[k] = vals[self.slots]
        self.yaw[k] = vals[self.yaw_slots[0]] + 2 * np.pi * vals[self.yaw_slots[1]]
        self.valid[k] = self.ecu.c[rs.C_OUTPUTS_VALID]
        np.take(vals, self.code_slots, out=self._code_buf, mode="clip")  # no buffer
        self.codes_sent[k] = self._code_buf  # small integers: exact in int8
        np.take(self.ecu.inputs.values, self.input_slots, out=self.inputs[k])
        if self.sigma_slots is not None:
            np.take(self.ecu.y, self.sigma_slots, out=self.sigma[k])

    def sigmas(self, n: int) -> dict[str, np.ndarray]:
        """The stated 1-sigma of each estimate in ``SIGMAS``, aligned like ``result(n)``'s."""
        m = max(n - ALIGN_CYCLES, 0)
        return {name: self.sigma[:m, i] for i, name in enumerate(SIGMAS)}

    def codes(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(quality (m x 21), sensor_fault (m), diag (m x len(DIAG_NAMES)))``, int8, of the
        cycles whose estimates ``result(n)`` returns (m = n - ALIGN_CYCLES)."""
        m = max(n - ALIGN_CYCLES, 0)
        c = self.codes_sent[:m]
        q = io.N_QUALITY
        return c[:, :q], c[:, q], c[:, q + 1 :]

    def result(self, n: int):
        a = ALIGN_CYCLES
        m = max(n - a, 0)
        truth = {name: self.truth[a:n, i] for i, name in enumerate(T.NAMES)}
        est = {name: self.est[:m, i] for i, name in enumerate(ESTIMATES)}
        est["yaw"] = self.yaw[:m]
        valid = self.valid[:m]
        scored_truth = {k: truth[k][valid == 1] for k in SCORED_TRUTH}
        scored_est = {k: est[k][valid == 1] for k in SCORED_TRUTH}
        if scored_truth["yaw"].size:
            scored_truth["yaw"] = scored_truth["yaw"] - scored_truth["yaw"][0]
            scored_est["yaw"] = scored_est["yaw"] - scored_est["yaw"][0]
        metrics = paper_metrics(scored_truth, scored_est) if valid.any() else {}
        metrics["valid_fraction"] = float(valid.mean()) if m else 0.0
        return self.t[:m], truth, est, valid, metrics
