"""Plant and ECU as two OS processes on udp_multicast inside a network namespace.

A third process (``udprecorder.py``: python-can's own bus and log writer) records the
traffic. Judged is what a shared 2-core box cannot change: every frame arrived and in order.
The plant's every input frame reached the ECU (its E2E counts, no repeat, jump or loss) and
the recorder; every cycle the ECU ran (its own count) is on the bus, its frames' counters and
cycle counter in sequence; and the estimates agree with the truth frames of the same log
about as well as the in-process run does. The frame rate is printed, never judged (CI saw 74
and 85 Hz; issue 26). A SocketCAN variant runs where the kernel has vcan.

Every process runs in a process group of its own, ended in ``finally`` (``procgroup``):
SIGTERM, SIGKILL after a grace period, so a run with SIGINT ignored neither hangs nor leaves
a process behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import socket
import sys
import time
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from tests.runtime.procgroup import Child
from vecu import dbc
from vecu.tools.buses.netns import NetNs, rt_prefix
from vecu.tools.rig.embedded import EmbeddedRun

GROUP = "239.74.163.7"
DURATION = 6.0
HERE = Path(__file__).resolve().parent
VECU = [sys.executable, "-m", "vecu.tools.cli"]
# the ECU with a receive buffer that a stall of the loaded box cannot overflow (bigrcvbuf.py)
VECU_BIGBUF = [sys.executable, str(HERE / "bigrcvbuf.py"), "vecu.tools.cli"]
RECORDER = [sys.executable, str(HERE / "udprecorder.py")]
DB = cantools.database.can.Database()
for _p in dbc.all_paths():
    DB.add_dbc_file(str(_p))
INPUTS = [m.name for m in cantools.database.load_file(str(dbc.path(dbc.INPUTS))).messages]
TRUTHS = [m.name for m in cantools.database.load_file(str(dbc.path(dbc.TRUTH))).messages]
OUTPUTS = [m.name for m in cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages]
STATUS = DB.get_message_by_name("ECU_STATUS")
COUNTER_MODULO = 15  # E2E alive counter 0..14
# ecu.com.e2e's receiver slots, as `vecu ecu --summary-json` writes them ("e2e": name -> slot)
RX_N_OK, RX_N_REPEATED, RX_N_WRONGSEQUENCE, RX_N_OKSOMELOST, RX_N_ERROR = 6, 7, 8, 9, 10
PLANT_LINE = re.compile(r"vecu plant: (\d+) frames over")


def _series(log_path):
    """(t, values) per message name from a python-can log, in the order recorded."""
    out: dict[str, list] = {}
    for msg in can.LogReader(str(log_path)):
        try:
            m = DB.get_message_by_frame_id(msg.arbitration_id)
        except KeyError:
            continue
        out.setdefault(m.name, []).append(
            (msg.timestamp, DB.decode_message(msg.arbitration_id, msg.data, decode_choices=False))
        )
    return out


def _steps(series, name: str, signal_name: str, modulo: int) -> np.ndarray:
    """The steps of a counter signal from frame to frame of one message, modulo its range."""
    values = np.array([v[signal_name] for _t, v in series[name]], dtype=np.int64)
    return np.diff(values) % modulo


def _score(series):
    """RMS of (estimate - latest truth before it) over the cycles with valid estimates."""
    truth = series["TRUTH_VEHICLE_SPEED"]
    tt = np.array([t for t, _ in truth])
    ev, et = [], []
    tq_truth = series["TRUTH_WHEEL_TORQUE"]
    for (t, sp), (_, tq) in zip(
        series["EST_VEHICLE_SPEED"], series["EST_WHEEL_TORQUE"], strict=False
    ):
        k = np.searchsorted(tt, t) - 1
        if k < 1 or sp["VX"] <= -327 or tq["T_FL"] <= -4096:
            continue
        ev.append(sp["VX"] - truth[k][1]["VX"])
        et.append(tq["T_FL"] - tq_truth[k][1]["T_FL"])
    return np.sqrt(np.mean(np.square(ev))), np.sqrt(np.mean(np.square(et))), len(ev)


def _session(ns: NetNs, tmp_path: Path) -> tuple[Path, dict, int]:
    """Recorder, ECU and plant in the namespace; (log, the ECU's summary, plant frames)."""
    bus = ["--interface", "udp_multicast", "--channel", GROUP]
    log = tmp_path / "traffic.log"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # SCHED_FIFO where permitted: two real-time processes on a loaded 2-core machine keep
    # their 10 ms period only with it, as on a real rig (the recorder too: not needed for
    # its count, its buffer holds seconds of traffic, but it keeps the log's times honest)
    rt = rt_prefix(50)
    with contextlib.ExitStack() as procs:  # each ended (its whole group) whatever happens
        rec = procs.enter_context(Child(
            [*ns.prefix(), *rt_prefix(40), *RECORDER, "udp_multicast", GROUP, str(log),
             hex(STATUS.frame_id)], stdin=True, env=env))  # fmt: skip
        rec.wait_for("recording", timeout=120, stream="out")
        # the ECU runs until stopped: a plant that compiles its kernels on a cold cache may
        # take many seconds before its first frame
        ecu = procs.enter_context(Child(
            [*ns.prefix(), *rt, *VECU_BIGBUF, "ecu", *bus, "--duration", "300",
             "--summary-json", str(tmp_path / "ecu.json")], stdout=False, env=env))  # fmt: skip
        ecu.wait_for("running on", timeout=180)
        plant = procs.enter_context(Child(
            [*ns.prefix(), *rt, *VECU, "plant", *bus, "--model", "twotrack", "--realtime",
             "--duration", str(DURATION)], env=env))  # fmt: skip
        assert plant.wait(timeout=180) == 0, plant.text()
        # the ECU has taken the plant's last frame once two of its cycles ran behind the
        # recorder's marker (udprecorder.py): no time to wait out, no frame left in flight
        rec.send("drain")
        rec.wait_for("drained", timeout=120, stream="out")
        assert ecu.stop(signal.SIGTERM, timeout=60) == 0, ecu.text()
        assert rec.stop(signal.SIGTERM, timeout=60) == 0, rec.text()
    sent = PLANT_LINE.search(plant.text())
    assert sent, plant.text()
    return log, json.loads((tmp_path / "ecu.json").read_text()), int(sent.group(1))


@pytest.mark.slow
@pytest.mark.netns
def test_plant_and_ecu_as_two_processes_on_udp_multicast(tmp_path):
    with NetNs() as ns:
        if not ns.ok:
            pytest.skip(ns.why)
        log, summary, plant_frames = _session(ns, tmp_path)
    series = _series(log)
    counters = summary["counters"]
    cycles = counters["cycles"]
    est = np.array([t for t, _ in series["EST_WHEEL_TORQUE"]])
    truth = np.array([t for t, _ in series["TRUTH_VEHICLE_SPEED"]])
    during = est[(est >= truth[0]) & (est <= truth[-1])]
    rate = (during.size - 1) / (during[-1] - during[0])
    print(f"cross-process: {rate:.1f} Hz of torque frames recorded", summary["realtime"])
    # every frame the plant sent is on the bus, each message's counter in sequence
    recorded = {name: len(series.get(name, [])) for name in INPUTS + TRUTHS}
    assert sum(recorded.values()) == plant_frames, (recorded, plant_frames)
    for name in INPUTS + TRUTHS:
        steps = _steps(series, name, "COUNTER", COUNTER_MODULO)
        assert np.all(steps == 1), (name, np.flatnonzero(steps != 1)[:5], steps[steps != 1][:5])
    # ... and the ECU took them in order (its E2E verdicts): never a repeat, a jump back or a
    # broken frame. Two free-running 100 Hz clocks (plant and ECU, two processes) drift: now
    # and then one ECU cycle finds two frames of a message and takes the newest, the next
    # reads "OK, some lost" (seen with no late cycle at all): not a loss between the nodes,
    # which the bus's own counters above rule out; so only most frames are required taken
    for name in INPUTS:
        rx = summary["counters"]["e2e"][name]
        bad = [rx[str(k)] for k in (RX_N_REPEATED, RX_N_WRONGSEQUENCE, RX_N_ERROR)]
        ok, lost = rx[str(RX_N_OK)], rx[str(RX_N_OKSOMELOST)]
        assert bad == [0, 0, 0], (name, rx)
        assert 0.5 * recorded[name] <= ok and ok + lost <= recorded[name], (name, rx)
    # every cycle the ECU ran is on the bus: each output once per cycle, in sequence
    assert counters["tx_errors"] == 0 and counters["tx_frames"] == cycles * len(OUTPUTS)
    for name in OUTPUTS:
        assert len(series[name]) == cycles, (name, len(series[name]), cycles)
        steps = _steps(series, name, "COUNTER", COUNTER_MODULO)
        assert np.all(steps == 1), (name, np.flatnonzero(steps != 1)[:5])
    assert np.all(_steps(series, "ECU_STATUS", "CYCLE_COUNTER", 256) == 1)
    # the ECU ran before the plant's first frame and after its last
    assert est[0] < truth[0] and est[-1] > truth[-1]
    vx_rms, tq_rms, n = _score(series)
    # a sample to compute an RMS from (how many cycles the ECU ran in the plant's 6 s is
    # the box's load, not judged; 100 % of them is about 600, a stalled box still > 50)
    assert n >= 50, (n, cycles)
    # the same scenario in one process, lockstep
    ref = EmbeddedRun(model="twotrack", duration=DURATION).run()
    ok = ref.valid == 1
    ref_vx = float(np.sqrt(np.mean((ref.est["vx"][ok] - ref.truth["vx"][ok]) ** 2)))
    ref_tq = float(np.sqrt(np.mean((ref.est["torque_FL"][ok] - ref.truth["torque_FL"][ok]) ** 2)))
    # across processes the estimate is compared with a truth frame up to one cycle older
    # (real-time phase between two processes), which adds up to ax * 10 ms to the Vx error
    assert vx_rms < ref_vx + 0.05, (vx_rms, ref_vx)
    assert tq_rms < 2 * ref_tq + 25.0, (tq_rms, ref_tq)


def _has_vcan() -> str | None:
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN (SocketCAN) support"
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except OSError as exc:
        return f"this kernel has no SocketCAN ({exc.strerror}); the test runs where vcan exists"
    if not os.path.exists("/sys/class/net/vcan0"):
        return "no vcan0 device (create it with tools/scripts/vcan.sh)"
    return None


@pytest.mark.slow
@pytest.mark.skipif(_has_vcan() is not None, reason=str(_has_vcan()))
def test_plant_and_ecu_on_socketcan_vcan0(tmp_path):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    bus_args = ["--interface", "socketcan", "--channel", "vcan0"]
    listener = can.Bus(interface="socketcan", channel="vcan0")
    try:
        with contextlib.ExitStack() as procs:  # each ended (its whole group) whatever happens
            ecu = procs.enter_context(
                Child([*VECU, "ecu", *bus_args, "--duration", "6"], stdout=False, env=env)
            )
            ecu.wait_for("running on", timeout=180)
            plant = procs.enter_context(Child(
                [*VECU, "plant", *bus_args, "--model", "twotrack", "--realtime",
                 "--duration", "3"], env=env))  # fmt: skip
            assert plant.wait(timeout=120) == 0, plant.text()
            est = []
            t_end = time.monotonic() + 1.0
            while time.monotonic() < t_end:
                msg = listener.recv(0.1)
                if msg is not None and msg.arbitration_id == 0x300:
                    est.append(msg.timestamp)
            assert est  # the ECU still sends after the plant's run (its rate is not judged)
            assert ecu.stop(signal.SIGTERM, timeout=60) == 0, ecu.text()
    finally:
        listener.shutdown()
