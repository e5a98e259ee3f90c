"""The integrity monitor on the multi-body plant, every mode: a spike, a mis-scaled wheel, an
offset beyond its range — each flagged, the dependent estimates DEGRADED or INVALID in time.

Faults are injected in the plant's sensor suite (what the ABS or IMU would report), so the
frames on the bus are well formed (E2E, range): only the integrity monitor can notice them.
Stated times (ecu/runtime/integrity.py, quality.py, the DBC's ECU_DIAG / EST_QUALITY):
a spike is replaced and flagged in the cycle that receives it; a 3 % mis-scaled wheel is flagged
within 1 s (measured ~0.15 s); an offset beyond its range within 1 s of straight driving.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime.iomap import O_OFS_FLAG, O_Q, O_WS_FAULT, QI_FX, QI_R, QI_T, QI_VX, QI_YAW
from vecu.ecu.runtime.quality import Q_DEGRADED, Q_INVALID, Q_VALID
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.config import SensorConfig
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"paper": MODE_PAPER, "ekf": MODE_EKF}
FL, RR = 0, 3


class Recorder:
    """Wraps an EmbeddedRun: per cycle the quality codes, diagnostics and torque estimates."""

    def __init__(self, run: EmbeddedRun) -> None:
        self.run, self.rows = run, []
        inner = run.cycle

        def cycle(k: int, t_ns: int) -> None:
            inner(k, t_ns)
            e = run.ecu
            v, io = e.outputs.values, e.io
            self.rows.append(
                (
                    t_ns * 1e-9,
                    [v[io[O_Q + i]] for i in range(21)],
                    [v[io[O_WS_FAULT + k]] for k in range(4)],
                    [v[io[O_OFS_FLAG + i]] for i in range(3)],
                    e.x[16:20].copy(),  # T^ of the four wheels (observer.slots.T)
                )
            )

        run.cycle = cycle

    def series(self):
        t = np.array([r[0] for r in self.rows])
        q = np.array([r[1] for r in self.rows])
        ws = np.array([r[2] for r in self.rows])
        ofs = np.array([r[3] for r in self.rows])
        torque = np.array([r[4] for r in self.rows])
        return t, q, ws, ofs, torque


def _faulty(suite, fn) -> None:
    """Let ``fn(t_s, meas)`` alter every sample of the sensor suite before it is encoded."""
    sample = suite.sample

    def faulty_sample(t_ns: int):
        meas = sample(t_ns)
        fn(t_ns * 1e-9, meas)
        return meas

    suite.sample = faulty_sample


@pytest.mark.parametrize("mode", MODES)
def test_single_sample_spike_is_rejected_and_flagged(mode):
    run = EmbeddedRun("paper_braking_in_turn", mode=MODES[mode], truth=False, duration=3.0)

    def spike(t: float, meas) -> None:
        if abs(t - 2.5) < 1e-6:
            meas[S.WS + FL] += 8.0  # one sample, 8 rad/s (2.8 m/s) off

    _faulty(run.suite, spike)
    rec = Recorder(run)
    res = run.run()
    t, q, ws, _ofs, torque = rec.series()
    k = int(np.argmin(np.abs(t - 2.5)))
    assert res.counters["spikes_FL"] == 1
    assert ws[k, FL] == 1 and ws[k - 1, FL] == 0  # flagged in the cycle that received it
    assert q[k, QI_T + FL] >= Q_DEGRADED and q[k, QI_FX + FL] >= Q_DEGRADED
    assert (ws[k : k + 99, FL] == 1).all()  # and for a second
    # the spike never reached the observer: no torque jump (paper mode alone: ~2000 N m)
    assert np.max(np.abs(np.diff(torque[k - 5 : k + 20, FL]))) < 60.0
    assert res.counters["spikes_FR"] == res.counters["spikes_RR"] == 0


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scale", [1.03, 1.27])
def test_mis_scaled_wheel_is_flagged_within_a_second(mode, scale):
    run = EmbeddedRun("paper_braking_in_turn", mode=MODES[mode], truth=False, duration=4.0)

    def wrong_tire(t: float, meas) -> None:
        if t >= 2.0:
            meas[S.WS + RR] *= scale  # e.g. the wrong tire size fitted

    _faulty(run.suite, wrong_tire)
    rec = Recorder(run)
    res = run.run()
    t, q, ws, _ofs, _torque = rec.series()
    before, flagged = t < 2.0, np.flatnonzero(ws[:, RR] == 2)
    assert not (ws[before] == 2).any()  # no false alarm before the fault
    assert flagged.size and t[flagged[0]] < 3.0, "flagged within 1 s"
    after = t > t[flagged[0]]
    assert (ws[after, RR] == 2).all() and not (ws[after][:, [0, 1, 2]] == 2).any()
    for base in (QI_T, QI_FX):
        assert (q[after, base + RR] == Q_INVALID).all()
    assert (q[after, QI_VX] >= Q_DEGRADED).all()
    # the run's summary cannot call this valid: a third of it is not VALID
    c = res.counters
    assert c["quality_cycles_valid"] < 0.7 * res.t.size
    assert c["inconsistent_cycles_RR"] > 0


@pytest.mark.parametrize("mode", MODES)
def test_gyro_offset_beyond_its_range_is_flagged(mode):
    imu = SensorConfig().imu.__class__(offset_yaw_rate=np.radians(4.0))  # 4 deg/s
    sensors = SensorConfig(imu=imu)
    run = EmbeddedRun(
        "paper_braking_in_turn", mode=MODES[mode], sensors=sensors, truth=False, duration=3.0
    )
    rec = Recorder(run)
    res = run.run()
    t, q, _ws, ofs, _torque = rec.series()
    flagged = np.flatnonzero(ofs[:, 0] == 1)
    # the scenario drives straight for its first second: judged after 1 s of it
    assert flagged.size and t[flagged[0]] <= 1.2
    after = t > t[flagged[0]]
    assert (q[after, QI_R] == Q_INVALID).all() and (q[after, QI_YAW] == Q_INVALID).all()
    assert res.counters["offset_cycles_gyro"] > 0


def test_offsets_within_their_range_raise_no_flag():
    """The 'offsets' preset (0.5 deg/s, 0.1 m/s^2) is what the estimator must absorb."""
    from vecu.plant.sensors.config import offsets

    for mode in MODES.values():
        run = EmbeddedRun("paper_braking_in_turn", mode=mode, sensors=offsets(), truth=False)
        rec = Recorder(run)
        res = run.run()
        _t, q, ws, ofs, _torque = rec.series()
        assert not ofs.any() and not ws.any()
        assert res.counters["quality_cycles_valid"] > 0.9 * res.t.size
        assert (q[200:, QI_YAW] == Q_VALID).mean() > 0.95
