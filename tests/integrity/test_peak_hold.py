"""Hard braking at the tires' peak (``ecu.runtime.peakhold``, ``slips.PEAK_RELEASE``;
``crosscheck``'s low-passed ax limit): fault-free, nothing is named; a wheel fault met in the
hold is not sent VALID.

The plant has no ABS: at 0.75-0.9 g its rear wheels reach their tire's peak, and one may lock.
There the expected slips say nothing (the curve's top is flat), so the axles' check holds from
USE_MAX of the peak until every wheel is below PEAK_RELEASE; meanwhile what rests on the wheels
is DEGRADED if the axle's residual goes on growing, and settling after the hold. Oracle: the
integrity bench's own verdict (``tools.bench.integrity_verdict.compare``: a VALID figure within
1.5x its fault-free value, or within the goal) and the ECU's flag counters. Runs nobody tuned
on: a Monte Carlo car of the false-alarm campaign (heavier, higher CG, more grip than the ECU's
calibration), and the catalogue's wheel faults with their 2 s onset inside the braking.
"""

from __future__ import annotations

import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.plant.sensors.config import PRESETS
from vecu.tools.bench.integrity import NONE, measure
from vecu.tools.bench.integrity_verdict import compare
from vecu.tools.cli.vary import parse_vary
from vecu.tools.rig.embedded import EmbeddedRun

# sample 0 of tools/campaign/examples/false_alarms.toml's spread (seed 7)
HEAVIER = "mass=1.025019; cg_height=1.014937; friction=1.027569; gyro_offset=-0.109917"


NAMED = ("inconsistent_cycles_", "xflag_cycles_")  # the run's counters of a sensor named


def _flags(res) -> dict[str, int]:
    return {k: v for k, v in res.counters.items() if k.startswith(NAMED) and v}


@pytest.mark.parametrize("mode", [MODE_EKF, MODE_PAPER], ids=["ekf", "paper"])
def test_a_heavier_car_braking_at_its_rear_tires_peak_has_nothing_named(mode):
    # vehicle 2, 0.86 g stop: the rear wheels' share of M ax went 0.98 -> 0.87-0.94 of their
    # peak; without the hysteresis their residual reached 0.0247 > 0.02 and ax, which
    # "explained" it, was named for 1.1-2.1 s
    vary = parse_vary(HEAVIER)
    run = EmbeddedRun("hard_braking_stop", vehicle=2, sensors=vary.sensors(PRESETS["realistic"]()),
                      variation=vary.plant, mode=mode, truth=False, bus="lockstep")  # fmt: skip
    res = run.run()
    assert _flags(res) == {}
    assert res.sensor_fault.sum() == 0


def test_a_released_stop_does_not_name_ax():
    # vehicle 1, 0.9 g stop: at the release the wheels' slips recovered and dv/dt led ax by
    # 3 m/s^2 for 0.1 s; with ax's limit falling to its floor in a cycle, ax was named 0.65 s
    run = EmbeddedRun("hard_braking_stop", vehicle=1, mode=MODE_EKF, truth=False, bus="lockstep")
    res = run.run()
    assert _flags(res) == {}
    assert res.sensor_fault.sum() == 0


@pytest.mark.parametrize("fault", ["wheel_scale_RR_10pct", "wheel_swap_FL_RL"])
def test_a_wheel_fault_met_in_the_hold_is_not_sent_valid(fault):
    # vehicle 1, 0.8 g braking and release, the fault at 2 s inside the 1.1 s hold: RR 10 %
    # off moved FL's and FR's torques (sent VALID) 120 N m RMS; the swap read as nothing once
    # coasting, while the filter settled from what it had taken in the hold
    ref = measure(NONE, "hard_braking_release", 1, "ekf")
    row = measure(fault, "hard_braking_release", 1, "ekf")
    assert compare(row, ref)["misses"] == []
    assert row["detect_s"] is not None  # and named once the hold is over
