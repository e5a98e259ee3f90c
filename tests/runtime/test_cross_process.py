"""Plant and ECU as two OS processes on udp_multicast inside a network namespace.

A third process (python-can's own ``can.logger``) records the traffic. The estimates
must arrive through the plant's run (their rate is reported, not judged: a shared box's
load) and agree with the truth frames of the same log about as well as the in-process run
does. A SocketCAN variant runs where the kernel has vcan.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import can
import cantools
import numpy as np
import pytest

import dbc
from tools.embedded import EmbeddedRun
from tools.netns import NetNs, rt_prefix

GROUP = "239.74.163.7"
DURATION = 6.0
VECU = [sys.executable, "-m", "tools.cli"]
DB = cantools.database.can.Database()
for _p in dbc.all_paths():
    DB.add_dbc_file(str(_p))


def _wait_for(proc, text: str, timeout: float) -> list[str]:
    """Collect proc's stderr lines in a thread until ``text`` appears (the ECU says so)."""
    lines: list[str] = []

    def pump():
        for line in proc.stderr:
            lines.append(line)

    threading.Thread(target=pump, daemon=True).start()
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if any(text in line for line in lines):
            return lines
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise AssertionError(f"{text!r} not seen in time; stderr: {''.join(lines)[-2000:]}")


def _series(log_path):
    """(t, values) per message name from a python-can log."""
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


@pytest.mark.slow
@pytest.mark.netns
def test_plant_and_ecu_as_two_processes_on_udp_multicast(tmp_path):
    with NetNs() as ns:
        if not ns.ok:
            pytest.skip(ns.why)
        bus = ["--interface", "udp_multicast", "--channel", GROUP]
        log = tmp_path / "traffic.log"
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        # SCHED_FIFO where permitted: two real-time processes on a loaded 2-core machine
        # keep their 10 ms period only with it, as on a real rig
        rt = rt_prefix(50)
        logger = [sys.executable, "-m", "can.logger", "-i", "udp_multicast", "-c", GROUP]
        # the recorder too: a starved logger drops datagrams, which would read as ECU cycles
        # lost (CI: 74 and 85 Hz logged with the recorder at normal priority)
        rec = subprocess.Popen([*ns.prefix(), *rt_prefix(40), *logger, "-f", str(log)], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        # the ECU runs until stopped (SIGINT once the plant is done): a plant that compiles
        # its kernels on a cold cache may take many seconds before its first frame
        ecu_cmd = [*VECU, "ecu", *bus, "--duration", "300",
                   "--summary-json", str(tmp_path / "ecu.json")]  # fmt: skip
        ecu = subprocess.Popen([*ns.prefix(), *rt, *ecu_cmd], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, env=env)  # fmt: skip
        try:
            _wait_for(ecu, "running on", timeout=180)
            plant_cmd = [*VECU, "plant", *bus, "--model", "twotrack", "--realtime",
                         "--duration", str(DURATION)]  # fmt: skip
            plant = subprocess.run([*ns.prefix(), *rt, *plant_cmd], capture_output=True,
                                   text=True, timeout=180, env=env)  # fmt: skip
            assert plant.returncode == 0, plant.stderr
            time.sleep(0.2)  # the last frames reach the ECU and the recorder
            ecu.send_signal(signal.SIGINT)
            ecu.wait(timeout=60)
            assert ecu.returncode == 0
        finally:
            for p in (ecu, rec):
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                p.wait(timeout=30)
            ecu.stderr.close()
    series = _series(log)
    est = np.array([t for t, _ in series["EST_WHEEL_TORQUE"]])
    truth = np.array([t for t, _ in series["TRUTH_VEHICLE_SPEED"]])
    # over the plant's run the ECU sends one torque frame per 10 ms cycle. The rate is
    # reported, not judged: on a shared 2-core box the recorder and the ECU lose cycles to
    # load (CI: 74 and 85 Hz recorded; issue 26). Judged is that the ECU ran through the
    # plant's run and that its estimates agree with the truth (below).
    during = est[(est >= truth[0]) & (est <= truth[-1])]
    rate = (during.size - 1) / (during[-1] - during[0])
    summary = json.loads((tmp_path / "ecu.json").read_text())
    print(f"cross-process: {rate:.1f} Hz of torque frames recorded", summary["realtime"])
    assert during.size > 0.5 * DURATION * 100, (rate, summary["counters"]["cycles"])
    vx_rms, tq_rms, n = _score(series)
    assert n > 0.8 * DURATION * 100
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
    ecu = subprocess.Popen(
        [*VECU, "ecu", *bus_args, "--duration", "6"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    listener = can.Bus(interface="socketcan", channel="vcan0")
    try:
        _wait_for(ecu, "running on", timeout=180)
        plant = subprocess.run(
            [*VECU, "plant", *bus_args, "--model", "twotrack", "--realtime", "--duration", "3"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert plant.returncode == 0, plant.stderr
        est = []
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            msg = listener.recv(0.1)
            if msg is not None and msg.arbitration_id == 0x300:
                est.append(msg.timestamp)
        assert len(est) >= 80
    finally:
        listener.shutdown()
        ecu.send_signal(signal.SIGINT)
        ecu.wait(timeout=30)
        ecu.stderr.close()
