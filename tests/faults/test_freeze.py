"""An outage of the wheel speeds longer than the coasting (the observer frozen), the IMU valid.

The ECU coasts G_COAST_CYCLES cycles, then freezes the observer until the wheel speeds are
back (``ecu.runtime.cycle``). Meanwhile the car goes on turning; what must hold:
  * the yaw angle goes on with the gyro (every mode): after the outage it is as good as
    without one (measured before: 10.7 deg after a 0.6 s freeze in a turn, vehicle 3);
  * the ekf mode's loads follow the IMU through the freeze (FZ stays sent, and right after
    the filter's restart they are the body's, not those of a body at rest: measured before,
    115 daN off on the restart).
The outage: every rear wheel-speed frame (0xA1) dropped for 0.5 s in the steady part of a
step steer (vehicle 2, multi-body plant, realistic sensors), against the same run without it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.rig.embedded import EmbeddedRun

OUTAGE = "drop:ids=0xA1,start=3.0,stop=3.5"
T0, T1 = 3.0, 3.5  # [s]


def _run(mode: int, faults: str | None):
    wrap = bus_wrapper(faults) if faults else None
    run = EmbeddedRun(
        "step_steer", model="mb", seed=0, sensors="realistic", mode=mode, vehicle=2,
        bus_wrapper=wrap,
    )  # fmt: skip
    return run.run()


MODES = {"paper": 0, "ekf": 2}


@pytest.fixture(scope="module")
def runs():
    """mode name -> (run without the outage, run with it)"""
    return {name: (_run(m, None), _run(m, OUTAGE)) for name, m in MODES.items()}


def _yaw_err_deg(res) -> np.ndarray:
    e = res.est["yaw"] - res.truth["yaw"]
    return np.degrees(np.arctan2(np.sin(e), np.cos(e)))


@pytest.mark.parametrize("mode", MODES)
def test_the_outage_froze_the_observer(runs, mode):
    _, out = runs[mode]
    c = out.counters
    assert c["coasted"] > 0 and c["resyncs"] == 1
    during = (out.t > T0 + 0.25) & (out.t < T1)
    assert not np.any(out.valid[during])  # the dependent estimates were sent invalid


@pytest.mark.parametrize("mode", MODES)
def test_the_yaw_angle_goes_on_with_the_gyro_through_the_freeze(runs, mode):
    clean, out = runs[mode]
    r = np.abs(clean.truth["yaw_rate"][(clean.t > T0) & (clean.t < T1)])
    assert r.min() > 0.1  # [rad/s] the car turns meanwhile: 3 deg or more over the outage
    after = (out.t > T1 + 0.3) & np.isfinite(out.est["yaw"])
    worse = np.abs(_yaw_err_deg(out)[after]).max() - np.abs(_yaw_err_deg(clean)[after]).max()
    assert worse < 0.1, f"yaw angle {worse:.2f} deg worse after the freeze"


def test_the_ekf_loads_follow_the_imu_through_the_freeze(runs):
    # (the paper mode sends the quasi-static loads of eq. 16 while frozen: SPEC's choice)
    clean, out = runs["ekf"]
    t = out.t
    for w in ("FL", "FR", "RL", "RR"):
        during = (t > T0 + 0.2) & (t < T1)
        assert np.all(np.isfinite(out.est[f"fz_{w}"][during]))
        e_out = np.abs(out.est[f"fz_{w}"] - out.truth[f"fz_{w}"])
        e_clean = np.abs(clean.est[f"fz_{w}"] - clean.truth[f"fz_{w}"])
        late = t > T0
        worst_out = np.nanmax(e_out[late])
        worst_clean = np.nanmax(e_clean[late])
        assert worst_out < worst_clean + 30.0, f"{w}: {worst_out:.0f} N vs {worst_clean:.0f} N"
        assert math.isfinite(worst_out)
