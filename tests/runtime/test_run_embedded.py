"""`vecu run` end to end in lockstep: the summary against truth, determinism, timeouts."""

from __future__ import annotations

import hashlib
import json

import can
import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.tools.cli import main
from vecu.tools.rig.embedded import EmbeddedRun

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)
# plant frames per cycle: one per message of the input and the truth DBC
N_PLANT = sum(
    len(cantools.database.load_file(str(dbc.path(n))).messages) for n in (dbc.INPUTS, dbc.TRUTH)
)


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.slow
def test_vecu_run_paper_scenario_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "max |eVx|" in text and "torque RMS error" in text
    doc = json.loads((out / "summary.json").read_text())
    m, c = doc["metrics"], doc["counters"]
    # Tolerances (multibody plant, realistic sensors): the speeds near the paper's figures,
    # torques within a band that catches a broken observer. See the closing notes for the
    # measured values against the paper's targets.
    assert m["vx_max_abs_err"] < 0.1
    assert m["vy_max_abs_err"] < 0.2
    assert m["yaw_rate_max_abs_err"] < 0.03
    assert m["torque_rms_err"] < 80.0
    assert m["fz_max_abs_err_daN"] < 60.0
    assert m["valid_fraction"] > 0.97
    assert c["cycles"] == 1001 and c["tx_frames"] == N_OUT * 1001
    assert c["frames_taken"] == 4 * 1001
    assert c["quant_violations"] == 0 and c["saturations"] == 0 and c["nonfinite"] == 0
    lines = (out / "traffic.log").read_text().splitlines()
    assert len(lines) == doc["frames_on_bus"] == (N_PLANT + N_OUT) * 1001
    assert lines[0].startswith("(1000000000.000000) vcan0 0A0#")  # LOG_EPOCH_S
    header = (out / "estimates.csv").read_text().splitlines()[0]
    assert header.startswith("t,valid,est_vx")


def test_same_seed_same_log(tmp_path):
    args = [
        "run",
        "--model",
        "twotrack",
        "--duration",
        "3",
        "--no-progress",
        "--no-report",
        "--seed",
    ]
    assert main([*args, "7", "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "7", "--out", str(tmp_path / "b")]) == 0
    assert main([*args, "8", "--out", str(tmp_path / "c")]) == 0
    a, b, c = (_sha(tmp_path / x / "traffic.log") for x in "abc")
    assert a == b
    assert a != c


class DropInputs(can.BusABC):
    """ECU-side test double: hides the wheel-speed frames during [t_stop, t_resume)."""

    DROP = (0x0A0, 0x0A1)

    def __init__(self, inner, clock, t_stop, t_resume):
        self.inner, self.clock = inner, clock
        self.t_stop, self.t_resume = t_stop, t_resume
        self.channel_info = "drop"
        super().__init__(channel="drop")

    def _recv_internal(self, timeout):
        while True:
            msg = self.inner.recv(0.0)
            if msg is None:
                return None, False
            if msg.arbitration_id in self.DROP and self.t_stop <= self.clock() < self.t_resume:
                continue
            return msg, False

    def send(self, msg, timeout=None):
        self.inner.send(msg, timeout)

    def shutdown(self):
        super().shutdown()


def test_wheel_speed_timeout_invalidates_dependent_outputs_and_recovers():
    t_stop, t_resume = 3.0, 3.5
    holder = {}

    def wrap(bus):
        holder["bus"] = DropInputs(bus, lambda: holder["run"].sim.t_ns * 1e-9, t_stop, t_resume)
        return holder["bus"]

    run = EmbeddedRun(model="twotrack", duration=5.0, bus_wrapper=wrap)
    holder["run"] = run
    res = run.run()
    holder["bus"].shutdown()
    t = res.t  # estimates sent at cycle t
    est = res.est
    dep_valid = np.isfinite(est["torque_FL"]) & np.isfinite(est["fx_RR"]) & np.isfinite(est["vx"])
    fz_valid = np.isfinite(est["fz_FL"])
    # the last good wheel-speed frame is taken at 2.99 s; the timeout (age > 3 cycles)
    # turns the dependent estimates invalid at the 4th cycle without a frame: 3.03 s
    first_invalid = t[np.argmax(~dep_valid & (t > 2.0))]
    assert first_invalid == pytest.approx(3.03, abs=1e-6)
    assert first_invalid - (t_stop - 0.01) <= 0.040 + 1e-9
    during = (t >= 3.03) & (t < t_resume)
    assert not dep_valid[during].any()
    assert fz_valid[(t > 1.0)].all()  # the loads depend on the IMU only: still valid
    # recovery: the first frame after the gap is a counter jump (WRONGSEQUENCE, not taken),
    # the next is taken; then 10 good cycles -> valid again at 3.5 + 0.01 + 0.10
    back = t[np.argmax(dep_valid & (t >= t_resume))]
    assert back == pytest.approx(t_resume + 0.01 + 0.09, abs=0.0151)
    assert dep_valid[t >= back].all()
    c = res.counters
    assert c["timeouts_WHEEL_SPEED_FRONT"] == 1 and c["timeouts_WHEEL_SPEED_REAR"] == 1
    assert c["timeouts_IMU_ACCEL_YAW"] == 0
