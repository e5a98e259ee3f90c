"""The sensors' cross-checks on the multi-body plant (ecu/runtime/crosscheck.py, integrity.py),
in the ekf mode (the default) and the paper mode: each fault of the plant's catalogue is found,
blamed on the right sensor, taken out of the filter, and what is still sent VALID stays right.

Faults come from ``plant.sensors.faults`` (onset 2 s, in the turn of the paper's braking in turn,
vehicle 2). "Sent VALID" is the per-estimate quality of EST_QUALITY (0), not the status frame's
input validity. Errors are compared with the same run without the fault (same seed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.integrity.runs import record
from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime.iomap import (
    O_ACCEL_FAULT,
    O_GYRO_FAULT,
    O_Q,
    O_SCALE_UNSURE,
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
from vecu.ecu.runtime.quality import Q_DEGRADED, Q_INVALID, Q_VALID
from vecu.ecu.runtime.slots import C_GYRO_SCALE, C_XFLAGS
from vecu.plant.sensors.config import PRESETS, SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.tools.buses.fault import FaultBus
from vecu.tools.rig.embedded import EmbeddedRun

MODES = {"ekf": MODE_EKF, "paper": MODE_PAPER}
ONSET = 2.0
WHEELS = ("FL", "FR", "RL", "RR")


class Rec:
    """One run's per-cycle quality codes, diagnostics and the errors of what was sent."""

    def __init__(
        self,
        mode: str,
        faults: tuple[SensorFault, ...] = (),
        duration: float = 6.0,
        scenario: str = "paper_braking_in_turn",
        vehicle: int = 2,
        preset: str | SensorConfig = "realistic",
    ):
        base = PRESETS[preset]() if isinstance(preset, str) else preset
        run = EmbeddedRun(
            scenario,
            mode=MODES[mode],
            vehicle=vehicle,
            sensors=dataclasses.replace(base, faults=faults),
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
                + [v[io[O_SCALE_UNSURE]]]
            )

        run.cycle = cycle
        self.res = run.run()
        a = np.array(rows)[: self.res.t.size]
        self.t = self.res.t
        self.q, self.ws = a[:, :21], a[:, 21:25]
        self.gyro, self.accel, self.steer, self.fault = a[:, 25], a[:, 26], a[:, 27], a[:, 28]
        self.unsure = a[:, 29]  # EST_QUALITY.SCALE_UNSURE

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
    ay = r v shows it. 3 % is within what a car loaded off its calibration reads (the roll's
    gravity): Vx DEGRADED, nothing named; 5 % is beyond: Vx INVALID, the speed scale named
    (ekf mode: a calibrated vehicle). The tires are wrong from the start: no step of the
    wheels' scale (``test_scale_step``), only the turn shows them."""
    for size, code in ((0.03, Q_DEGRADED), (0.05, Q_INVALID)):
        rec = Rec("ekf", (SensorFault("wheel_scale", WHEELS, size, 0.0),))
        low = np.flatnonzero((rec.t > ONSET) & (rec.q[:, QI_VX] >= code))
        assert low.size, f"a {size:.0%} wrong tire size is seen in the turn"
        assert (rec.q[low[0] :, QI_VX] >= code).all(), "and stays seen"
        assert not (rec.ws != 0).any() and not rec.accel.any(), "blamed on no single sensor"
        assert not rec.gyro.any(), "not the gyro"
        assert (rec.unsure[low[0] :] == 1).all(), "the reason is in EST_QUALITY"
        if code == Q_DEGRADED:
            assert not (rec.q[:, QI_VX] == Q_INVALID)[rec.t > 0.5].any(), "not named at 3 %"


def test_a_car_loaded_off_its_calibration_is_no_sensor_fault():
    """A Monte Carlo car 9.5 % heavier than vehicle 2's calibration (gyro offset 0.09 deg/s):
    the roll's gravity in ay is off its calibration, ay = r v read rho +2.0 % in the steady
    turn, and the gyro was named (its scale) with the yaw rate INVALID to the end (campaign
    tools/campaign/examples/false_alarms.toml, 6 of its first 33 runs)."""
    from dataclasses import replace

    from vecu.plant.scenarios import load as load_scenario
    from vecu.tools.cli.plantopts import sensor_config
    from vecu.tools.cli.vary import parse_vary

    vary = parse_vary("mass=1.095007; cg_height=1.003194; friction=0.973197; gyro_offset=0.0925")
    run = EmbeddedRun(
        replace(load_scenario("paper_braking_in_turn"), vehicle=2), mode=MODE_EKF,
        sensors=vary.sensors(sensor_config("realistic")), variation=vary.plant, bus="lockstep",
    )  # fmt: skip
    flags = record(run, lambda r: int(r.ecu.c[C_XFLAGS]) | int(r.ecu.c[C_GYRO_SCALE]) << 16)
    q_r = record(run, lambda r: r.ecu.outputs.values[r.ecu.io[O_Q + QI_R]])
    run.run()
    assert not any(row[1] for row in flags), "no cross-check flag on a fault-free car"
    assert not any(row[1] == Q_INVALID for row in q_r if row[0] > 0.5)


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


def test_a_calibration_that_does_not_fit_is_not_blamed_on_the_gyro():
    """The HIL rig's session (CI, 2026-12-23): the two-track plant has no roll, so its IMU reads
    no roll gravity, while vehicle 2's calibration has the ECU take 15.8 % of ay off for it.
    In the steady turn ay = r v then reads rho = -13.7 % and the wheels' yaw rate said the gyro
    was +1.5..+6.7 % high: the same sign, so the gyro was named (scale error) and the yaw rate
    sent INVALID to the end. A gyro scale error explains both only where they agree on its size.
    (Seed 0 and the rig's 0.5 s wheel-speed gap at 1.5 s: named at 3.84 s before the fix.)"""
    clock = {"run": None}

    def gap(inner):
        return FaultBus(
            inner, "drop:ids=0xA0/0xA1,start=1.5,stop=2.0",
            clock=lambda: round(clock["run"]._t_now * 1e9) if clock["run"] else 0,
        )  # fmt: skip

    run = EmbeddedRun(
        "paper_braking_in_turn", model="twotrack", mode=MODE_EKF, duration=5.0, bus_wrapper=gap
    )
    clock["run"] = run
    gyro = record(run, lambda r: r.ecu.outputs.values[r.ecu.io[O_GYRO_FAULT]])
    q_r = record(run, lambda r: r.ecu.outputs.values[r.ecu.io[O_Q + QI_R]])
    run.run()
    t, q = np.array([row[0] for row in q_r]), np.array([row[1] for row in q_r])
    assert (q[(t > 1.6) & (t < 1.9)] == Q_INVALID).all(), "the wheel speeds' gap was played"
    assert max(row[1] for row in gyro) == 0, "the gyro is not blamed for a calibration"
    after = t > 2.5  # after the gap (and its re-start), in the steady turn and its braking
    assert after.sum() > 200 and (q[after] != Q_INVALID).all()


@pytest.mark.parametrize("mode", MODES)
def test_an_imu_that_reads_no_gravity_is_no_wheel_scale_fault(mode):
    """Ideal sensors (the IMU without the roll's gravity): ay = r v read rho -1.5 % in the
    steady turn, over the verdict's 1 % floor, and the wheels' common scale was named (Vx
    INVALID from 3.7 s on, SENSOR_FAULT on 63 % of the cycles)."""
    rec = Rec(mode, (), duration=8.0, preset="ideal")
    assert not rec.fault.any(), "a fault-free car with ideal sensors flagged a sensor"
    assert not (rec.q[rec.t > 1.0, QI_VX] == Q_INVALID).any()


def _levelled() -> SensorConfig:
    """Realistic sensors with a levelled (gravity-compensated) IMU."""
    real = SensorConfig.realistic()
    return dataclasses.replace(real, imu=dataclasses.replace(real.imu, gravity=False))


@pytest.mark.parametrize("sensors", ["ideal", "levelled"])
@pytest.mark.parametrize("mode", MODES)
def test_a_levelled_imu_on_a_driven_turn_flags_nothing(mode, sensors):
    """Vehicle 1's acceleration in a turn (front drive, the inner front wheel slipping) with an
    IMU that reads no tilt's gravity (the ideal preset's, or a compensated one; the ECU is
    told so): the wheels' expected slips took its ay as it came, while the wheel loads'
    height was identified on a body-fixed IMU's readings (ay (1 + g k_r) in a steady turn).
    The inner front wheel's expected slip came out too small, and FL was named for 2.6 s
    (39 % of the cycles INVALID, Fx 0.084-0.089, torque RMS 33-36 N m)."""
    preset = _levelled() if sensors == "levelled" else sensors
    rec = Rec(mode, (), duration=7.0, scenario="accel_in_turn", vehicle=1, preset=preset)
    assert not rec.fault.any(), "a fault-free car with a levelled IMU flagged a sensor"
    assert (rec.q[rec.t > 1.0] != Q_INVALID).all()
