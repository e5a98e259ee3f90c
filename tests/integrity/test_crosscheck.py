"""The sensors' cross-checks on the multi-body plant (ecu/runtime/crosscheck.py, integrity.py),
in the ekf mode (the default) and the paper mode: each fault of the plant's catalogue is found,
blamed on the right sensor, taken out of the filter, and what is still sent VALID stays right.

Faults come from ``plant.sensors.faults`` (onset 2 s, in the turn of the paper's braking in turn,
vehicle 2). "Sent VALID" is the per-estimate quality of EST_QUALITY (0), not the status frame's
input validity. Errors are compared with the same run without the fault (same seed).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ecu.observer import MODE_EKF, MODE_PAPER
from ecu.runtime.iomap import (
    O_ACCEL_FAULT,
    O_GYRO_FAULT,
    O_Q,
    O_SENSOR_FAULT,
    O_STEER_FAULT,
    O_WS_FAULT,
    QI_FX,
    QI_FY,
    QI_R,
    QI_T,
    QI_VX,
    QI_VY,
    QI_YAW,
)
from ecu.runtime.quality import Q_INVALID, Q_VALID
from plant.sensors.config import SensorConfig
from plant.sensors.faults import SensorFault
from tools.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0
WHEELS = ("FL", "FR", "RL", "RR")


class Rec:
    """One run's per-cycle quality codes, diagnostics and the errors of what was sent."""

    def __init__(self, mode: str, faults: tuple[SensorFault, ...] = (), duration: float = 6.0):
        run = EmbeddedRun(
            "paper_braking_in_turn",
            mode=MODES[mode],
            vehicle=2,
            sensors=SensorConfig(faults=faults),
            duration=duration,
        )
        rows: list[list[float]] = []
        inner = run.cycle

        def cycle(k: int, t_ns: int) -> None:
            inner(k, t_ns)
            e = run.ecu
            v, io = e.outputs.values, e.io
            rows.append(
                [v[io[O_Q + i]] for i in range(21)]
                + [v[io[O_WS_FAULT + k]] for k in range(4)]
                + [v[io[i]] for i in (O_GYRO_FAULT, O_ACCEL_FAULT, O_STEER_FAULT, O_SENSOR_FAULT)]
            )

        run.cycle = cycle
        self.res = run.run()
        a = np.array(rows)[: self.res.t.size]
        self.t = self.res.t
        self.q, self.ws = a[:, :21], a[:, 21:25]
        self.gyro, self.accel, self.steer, self.fault = a[:, 25], a[:, 26], a[:, 27], a[:, 28]

    def error(self, name: str) -> np.ndarray:
        return np.abs(self.res.est[name] - self.res.truth[name])

    def valid_max(self, name: str, qi: int) -> float:
        """The largest error of ``name`` in the cycles it was sent VALID (0 if never)."""
        ok = self.q[:, qi] == Q_VALID
        return float(np.max(self.error(name)[ok])) if ok.any() else 0.0

    def detected(self) -> float:
        """Seconds from the onset to the first cycle with SENSOR_FAULT (inf: never)."""
        hit = np.flatnonzero((self.t >= ONSET) & (self.fault == 1))
        return float(self.t[hit[0]] - ONSET) if hit.size else math.inf


@pytest.fixture(scope="module")
def clean() -> dict[str, Rec]:
    return {m: Rec(m) for m in MODES}


def _fault(kind: str, **kw) -> tuple[SensorFault, ...]:
    return (SensorFault(kind, onset=ONSET, **kw),)


@pytest.mark.parametrize("mode", MODES)
def test_fault_free_runs_raise_no_flag(mode, clean):
    rec = clean[mode]
    assert not rec.fault.any(), "a fault-free run flagged a sensor"
    assert not (rec.ws != 0).any() and not rec.gyro.any() and not rec.steer.any()


@pytest.mark.parametrize("mode", MODES)
def test_a_gyro_spike_is_replaced_and_the_yaw_angle_keeps_no_step(mode, clean):
    rec = Rec(mode, _fault("gyro_spike", size=1.0))
    k = int(np.argmin(np.abs(rec.t - ONSET)))
    assert rec.gyro[k] == 1 and (rec.gyro[k : k + 90] == 1).all()  # SPIKE, for a second
    assert not (rec.ws != 0).any(), "a gyro spike must not be blamed on the wheels"
    yaw = np.abs(rec.res.est["yaw"] - clean[mode].res.est["yaw"])
    assert np.nanmax(yaw[k:]) < math.radians(0.02), "the spike reached the yaw angle"


@pytest.mark.parametrize("mode", MODES)
def test_a_stuck_gyro_is_taken_out_and_its_yaw_is_never_sent_valid(mode, clean):
    rec = Rec(mode, _fault("gyro_stuck"))
    found = np.flatnonzero(rec.gyro >= 2)
    assert found.size and rec.t[found[0]] - ONSET < 1.0, "a stuck gyro is found within 1 s"
    after = rec.t >= rec.t[found[0]]
    assert (rec.q[after, QI_YAW] == Q_INVALID).all(), "the yaw angle is lost for good"
    assert not (rec.ws != 0).any(), "a gyro fault must not be blamed on the wheels"
    # what was still sent VALID before it was found is off by no more than the check's limit
    # (0.04 rad/s + 10 % of the yaw rate, low-passed over 0.3 s: the wheels' yaw rate is noisy)
    assert rec.valid_max("yaw_rate", QI_R) < 0.1


@pytest.mark.parametrize("mode", MODES)
def test_a_gyro_offset_step_in_a_turn_is_the_gyros_not_two_wheels(mode):
    """5 deg/s from 2 s, in the turn: both axles disagree with the gyro the same way (it was
    blamed on FR and RL, and the yaw angle went on VALID 141x its fault-free error)."""
    rec = Rec(mode, _fault("gyro_offset", size=math.radians(5.0)))
    found = np.flatnonzero(rec.gyro >= 2)
    assert found.size and rec.t[found[0]] - ONSET < 1.0
    assert not (rec.ws != 0).any(), "a gyro fault must not be blamed on the wheels"
    assert (rec.q[rec.t >= rec.t[found[0]], QI_YAW] == Q_INVALID).all()


def test_a_gyro_scale_error_is_found_in_a_steady_turn():
    """10 % too much yaw rate (under the vote's limit) sent the ekf's yaw 72x its fault-free
    error VALID: in a steady turn ay = r v and the wheels' own yaw rate name the gyro."""
    rec = Rec("ekf", _fault("gyro_scale", size=0.1))
    found = np.flatnonzero(rec.gyro >= 2)
    assert found.size, "a gyro scale error is found in the steady turn"
    assert (rec.q[rec.t >= rec.t[found[0]], QI_YAW] == Q_INVALID).all()
    running = rec.t > 0.5  # (the first cycles are INVALID: the observer starts)
    assert not (rec.ws != 0).any(), "not a wheel"
    assert not (rec.q[running, QI_VX] == Q_INVALID).any(), "not the wheels' common scale"


@pytest.mark.parametrize("mode", MODES)
def test_a_flipped_ay_is_blamed_on_the_accelerometer_not_the_wheels(mode):
    rec = Rec(mode, _fault("ay_sign"))
    # vehicle 2 is calibrated: the roll's gravity is known and the check is tight (the turn's
    # ay is ~1 m/s^2 at the onset; with the uncalibrated allowance it took 0.3 s)
    assert rec.detected() < 0.1 and (rec.accel[rec.t > ONSET + 0.1] == 1).all()
    assert not (rec.ws != 0).any(), "an ay fault must not be blamed on the wheels"
    # out of the filter, ay no longer holds Fx and the torques either: not VALID from then on
    after = rec.t > ONSET + 0.1
    for base in (QI_FX, QI_T):
        assert (rec.q[after][:, base : base + 4] != Q_VALID).all()


@pytest.mark.parametrize("mode", MODES)
def test_a_flipped_steering_sign_takes_the_lateral_estimates_down(mode, clean):
    rec = Rec(mode, _fault("steer_sign"))
    found = np.flatnonzero(rec.steer == 1)
    assert found.size and rec.t[found[0]] - ONSET < 1.0
    after = rec.t >= rec.t[found[0]]
    assert (rec.q[after, QI_VY] == Q_INVALID).all()
    assert (rec.q[after][:, QI_FY : QI_FY + 4] == Q_INVALID).all()


@pytest.mark.parametrize("mode", MODES)
def test_a_wheel_mis_scaled_below_the_old_limit_is_taken_out(mode, clean):
    """1.5 % on RR (under the fast stage's 2 %) was sent VALID with Fx 0.375, torque 108 N m."""
    rec = Rec(mode, _fault("wheel_scale", wheels=("RR",), size=0.015))
    found = np.flatnonzero(rec.ws[:, 3] == 2)
    assert found.size and rec.t[found[0]] - ONSET < 0.5
    after = rec.t > rec.t[found[0]]
    assert (rec.ws[after, 3] == 2).all() and not (rec.ws[after][:, :3] != 0).any()
    for base in (QI_T, QI_FX):
        assert (rec.q[after, base + 3] == Q_INVALID).all()
    # the other wheels stay right where they are sent VALID (1.5x their fault-free error)
    for k, w in enumerate(WHEELS[:3]):
        for name, base, floor in ((f"torque_{w}", QI_T, 20.0), (f"fx_{w}", QI_FX, 60.0)):
            ref = clean[mode].valid_max(name, base + k)
            assert rec.valid_max(name, base + k) <= 1.5 * ref + floor, name


@pytest.mark.parametrize("mode", MODES)
def test_an_axle_mis_scaled_as_a_whole_is_taken_out(mode):
    rec = Rec(mode, _fault("wheel_scale", wheels=("RL", "RR"), size=0.03))
    found = np.flatnonzero((rec.ws[:, 2] == 2) & (rec.ws[:, 3] == 2))
    assert found.size and rec.t[found[0]] - ONSET < 0.5, "the rear axle is found"
    after = rec.t > rec.t[found[0]]
    assert not (rec.ws[after][:, :2] != 0).any(), "the front axle is not blamed"
    for k in (2, 3):
        assert (rec.q[after, QI_T + k] == Q_INVALID).all()
    # the front axle alone carries the torques and Fx then: not VALID (measured: 2000 N off
    # at the end of the braking)
    for k in (0, 1):
        assert (rec.q[after, QI_T + k] != Q_VALID).all() and (
            rec.q[after, QI_FX + k] != Q_VALID
        ).all()


def test_a_wrong_tire_size_on_every_wheel_takes_vx_down():
    """All four wheels 3 % fast (a wrong tire size) sent Vx 0.6 m/s off VALID: in a steady turn
    ay = r v shows it, and Vx is sent INVALID (ekf mode: a calibrated vehicle)."""
    rec = Rec("ekf", _fault("wheel_scale", wheels=WHEELS, size=0.03))
    bad = np.flatnonzero((rec.t > ONSET) & (rec.q[:, QI_VX] == Q_INVALID))
    assert bad.size, "a wrong tire size is found in the turn"
    assert (rec.q[bad[0] :, QI_VX] == Q_INVALID).all(), "and stays found"
    assert not (rec.ws != 0).any() and not rec.accel.any(), "blamed on no single sensor"


def test_a_steering_offset_from_the_start_is_learnt_and_costs_no_yaw(clean):
    """A steering-wheel zero 3 deg off stopped the ekf's offset learning: yaw 0.04 -> 3.96 deg
    (measured now: 0.22 deg, against 0.06 without the offset)."""
    rec = Rec("ekf", (SensorFault("steer_offset", size=3.0, onset=0.0),))
    assert not rec.steer.any(), "3 deg is within the plausible range: learnt, not flagged"
    # SPEC 5's integrity goal: within 1.5x the fault-free error, or within the accuracy goal
    assert _yaw_error(rec) <= max(1.5 * _yaw_error(clean["ekf"]), math.radians(0.37))


def _yaw_error(rec: Rec) -> float:
    """Max |yaw error| [rad] over the cycles sent VALID, from the first of them (erratum 8:
    the yaw angle is an open-loop integral, scored from where it starts)."""
    ok = np.flatnonzero(rec.q[:, QI_YAW] == Q_VALID)
    est, truth = rec.res.est["yaw"][ok], rec.res.truth["yaw"][ok]
    return float(np.max(np.abs((est - est[0]) - (truth - truth[0]))))
