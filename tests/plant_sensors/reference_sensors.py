"""The sensor suite's and the broadcaster's per-sample Python before issue 25, kept verbatim as
the reference the compiled ones are held to (``test_sensor_kernels.py``)."""

from __future__ import annotations

import math

import numpy as np

from vecu.plant import truth as T
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.abs_wheel import abs_advance

G = 9.80665


def imu_sample(imu, n: np.ndarray, truth: np.ndarray, out: np.ndarray) -> None:
    """The former ``Imu.sample`` (its draws into ``n``, its own scratch)."""
    ax = truth[T.AX]
    ay = truth[T.AY]
    r = truth[T.YAW_RATE]
    if imu._gravity:
        st, ct = math.sin(truth[T.PITCH]), math.cos(truth[T.PITCH])
        sp, cp = math.sin(truth[T.ROLL]), math.cos(truth[T.ROLL])
        ax, ay, r = ct * ax - st * G, cp * ay + sp * (st * ax + ct * G), cp * ct * r
    if imu._noisy:
        imu.rng.standard_normal(out=n)
        n *= imu.sigma
    out[S.AX] = ax + imu.bias[0] + n[0]
    out[S.AY] = ay + imu.bias[1] + n[1]
    out[S.YAW_RATE] = r + imu.bias[2] + n[2]
    out[S.IMU_QUALITY] = S.Q_OK


def sas_sample(sas, truth: np.ndarray, out: np.ndarray) -> None:
    """The former ``SteeringAngleSensor.sample``."""
    v = truth[T.SWA]
    if sas.sigma > 0.0:
        v += sas.sigma * sas.rng.standard_normal()
    if sas.resolution > 0.0:
        v = sas.resolution * math.floor(v / sas.resolution + 0.5)
    out[S.SWA] = v
    out[S.SAS_QUALITY] = S.Q_OK


class ReferenceSuite:
    """The former ``SensorSuite.on_plant_step`` and ``sample`` on a suite's own sensors."""

    def __init__(self, suite) -> None:
        self.s = suite
        self.t_abs = -1
        self.t_step = -1
        self.n = np.zeros(3)

    def on_plant_step(self, truth: np.ndarray, t_ns: int) -> None:
        s, a = self.s, self.s.abs
        np.copyto(s.truth, truth)
        self.t_step = t_ns
        if s._edge_timing:
            omega = s.truth[T.OMEGA : T.OMEGA + 4]
            if self.t_abs < 0:
                a.omega_prev[:] = omega
            else:
                abs_advance(a.phi, a.omega_prev, a.j_next, a.ring, a.head, a.count, a.bounds,
                            omega, self.t_abs, t_ns, a.cfg.timer_res_ns)  # fmt: skip
            self.t_abs = t_ns

    def sample(self, t_ns: int) -> np.ndarray:
        s = self.s
        m = s.meas
        ws = m[S.WS : S.WS + 4]
        wq = m[S.WS_QUALITY : S.WS_QUALITY + 4]
        if s._edge_timing:
            s.abs.measure(t_ns, ws, wq)
        elif self.t_step >= 0:
            np.abs(s.truth[T.OMEGA : T.OMEGA + 4], out=ws)
            wq[:] = S.Q_OK
        imu_sample(s.imu, self.n, s.truth, m)
        sas_sample(s.sas, s.truth, m)
        if s.faults is not None:
            s.faults.apply(t_ns, m)
        s.samples += 1
        return m


class ReferenceSchedule:
    """The former ``Broadcaster.send_due`` schedule (which entries are due, slots skipped)."""

    def __init__(self, cycle_ns: list[int], phase_ns: list[int]) -> None:
        self.cycle_ns, self.phase_ns = cycle_ns, phase_ns
        self.next_k = [0] * len(cycle_ns)
        self.skipped = 0

    def next_due_ns(self) -> int:
        due = zip(self.next_k, self.cycle_ns, self.phase_ns, strict=True)
        return min(k * c + p for k, c, p in due)

    def due(self, t_ns: int) -> list[int]:
        out = []
        for e in range(len(self.next_k)):
            cycle, phase, k = self.cycle_ns[e], self.phase_ns[e], self.next_k[e]
            if k * cycle + phase > t_ns:
                continue
            out.append(e)
            k_new = (t_ns - phase) // cycle + 1
            self.skipped += k_new - k - 1
            self.next_k[e] = k_new
        return out


def wrap_yaw(yaw: float) -> tuple[float, float]:
    """The former ``plant.broadcaster.wrap_yaw``."""
    if not math.isfinite(yaw):
        return math.nan, math.nan
    turns = math.floor((yaw + math.pi) / (2.0 * math.pi))
    return yaw - 2.0 * math.pi * turns, float(turns)
