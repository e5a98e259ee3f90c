"""`vecu replay` of our own lockstep run's log reproduces the run bit for bit; bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.ecu.com import e2e
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.cli import main
from vecu.tools.replay.runner import Replayer
from vecu.tools.rig.embedded import ESTIMATES, EmbeddedRun

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

OUT_IDS = {m.frame_id for m in cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages}
FIXTURE = Path(__file__).resolve().parents[1] / "data" / "inspect" / "frames.log"


def _read(path) -> list[can.Message]:
    with can.LogReader(str(path)) as reader:
        return list(reader)


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("own")
    log = d / "traffic.log"
    res = EmbeddedRun("paper_braking_in_turn", model="twotrack", seed=3, log_path=log,
                      duration=1.5).run()  # fmt: skip
    return log, res


def _ecu_frames(msgs):
    return [(round(m.timestamp, 6), m.arbitration_id, bytes(m.data)) for m in msgs
            if m.arbitration_id in OUT_IDS]  # fmt: skip


def test_replay_reproduces_the_ecu_frames_bit_for_bit(lockstep_run, tmp_path, capsys):
    log, res = lockstep_run
    assert main(["replay", str(log), "--out", str(tmp_path)]) == 0
    assert "timeouts 0" in capsys.readouterr().out
    recorded = _ecu_frames(_read(log))
    replayed = _ecu_frames(_read(tmp_path / "ecu.log"))
    assert len(recorded) == N_OUT * 151
    assert replayed == recorded
    # and the estimates table holds the in-process estimates
    with (tmp_path / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))
    m = res.t.size
    vx = np.array([float(r["est_vx"]) for r in rows[:m]])
    np.testing.assert_allclose(vx, res.est["vx"], rtol=1e-5, equal_nan=True)


def test_replayed_estimates_equal_the_in_process_ones(lockstep_run):
    log, res = lockstep_run
    ecu = ObserverEcu(None, params="cr_vehicle2")
    rep = Replayer(ecu).run(_read(log))
    m = res.t.size  # the run drops its last cycle (no truth to align it with)
    for key in (*ESTIMATES, "yaw"):
        np.testing.assert_array_equal(rep.est[key][:m], res.est[key], err_msg=key)
    np.testing.assert_array_equal(rep.valid[:m], res.valid)
    assert rep.counters["frames_taken"] == res.counters["frames_taken"]
    assert rep.counters["foreign_tx"] == 0  # the recorded ECU frames were not fed back


def _write_log(path: Path, msgs) -> None:
    w = can.CanutilsLogWriter(str(path))
    for m in msgs:
        w.on_message_received(m)
    w.stop()


def test_log_without_input_frames_is_one_sentence(tmp_path, capsys):
    log = tmp_path / "other.log"
    _write_log(log, [can.Message(timestamp=0.01 * i, arbitration_id=0x123, is_extended_id=False,
                                 data=b"\x00" * 8) for i in range(5)])  # fmt: skip
    assert main(["replay", str(log), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "has no frame of the ECU's input messages" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("name", "needle"),
    [("x.foo", "is not a log format python-can reads"), ("empty.log", "holds no CAN frames")],
)
def test_bad_logs_are_one_sentence(tmp_path, capsys, name, needle):
    p = tmp_path / name
    p.write_text("")
    assert main(["replay", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_short_fixture_replays(tmp_path, capsys):
    """A handful of frames, one corrupted: runs, counts the rejected frame, never valid."""
    rc = main(["replay", str(FIXTURE), "--out", str(tmp_path), "--json", "--allow-missing"])
    assert rc == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["cycles"] == 9 and doc["valid_fraction"] == 0.0
    wsf = doc["counters"]["e2e"]["WHEEL_SPEED_FRONT"]  # by name, not by column number
    assert wsf["ERROR"] == 1 and wsf["REPEATED"] == 1 and wsf["ACCEPTED"] == 2
    assert wsf["state"] == e2e.STATE_NAMES[e2e.VALID]
    assert 0.0 <= doc["counters"]["max_quant_err_lsb"] <= 0.5  # in LSB, not ppm
    # the missing message is named (a warning with --allow-missing, exit 2 without)
    assert "never seen in the log: ws_rl, ws_rr (WHEEL_SPEED_REAR (0xA1))" in out.err
    assert doc["counters"]["foreign_tx"] == 0  # the EST frame in the log is not fed back


def test_realtime_replay_paces_frames_onto_a_bus(lockstep_run, tmp_path, capsys, virtual_channel):
    log, _res = lockstep_run
    short = tmp_path / "short.log"
    every = log.read_text().splitlines()
    t0 = float(every[0][1 : every[0].index(")")])  # the lockstep log's epoch (LOG_EPOCH_S)
    lines = [x for x in every if float(x[1 : x.index(")")]) - t0 <= 0.2 + 1e-6]
    short.write_text("\n".join(lines) + "\n")
    rx = can.Bus(interface="virtual", channel=virtual_channel)
    try:
        args = ["--interface", "virtual", "--channel", virtual_channel, "--json"]
        rc = main(["replay", str(short), "--realtime", *args, "--out", str(tmp_path / "o")])
        got = []
        while (m := rx.recv(0.0)) is not None:
            got.append(m)
    finally:
        rx.shutdown()
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["cycles"] == 21 and doc["realtime"]  # paced: the rate keeper's summary
    ecu_frames = [m for m in got if m.arbitration_id in OUT_IDS]
    assert len(ecu_frames) == N_OUT * 21
    assert sum(m.arbitration_id == 0x0A0 for m in got) == 21  # inputs are replayed too
    recorded = [f[1:] for f in _ecu_frames(_read(short))]
    # Paced in real time on a shared machine a cycle can miss its deadline: ECU_STATUS then
    # counts it (byte 6, and so its CRC differs). Every estimate frame must be identical,
    # and the status frames identical apart from the deadline-miss count.
    got_pairs = [(m.arbitration_id, bytes(m.data)) for m in ecu_frames]
    assert [p for p in got_pairs if p[0] != 0x320] == [p for p in recorded if p[0] != 0x320]
    strip = lambda d: d[1:6] + d[7:]  # noqa: E731  (without CRC and DEADLINE_MISSES)
    assert [strip(d) for i, d in got_pairs if i == 0x320] == [
        strip(d) for i, d in recorded if i == 0x320
    ]


def test_a_cold_cache_is_announced(tmp_path, capsys, monkeypatch):
    """The first replay after an install compiles its kernels (the ECU's, the codec's and the
    block replay's own, about 30 s): it says so, as every command that compiles does; a user
    error before it is still one sentence without the notice."""
    from vecu.tools.cli import progress

    seen: list[tuple[str, tuple[str, ...]]] = []
    monkeypatch.setattr(
        progress, "compile_notice", lambda prefix, kernels, *a, **k: seen.append((prefix, kernels))
    )
    rc = main(["replay", str(FIXTURE), "--out", str(tmp_path / "o"), "--allow-missing"])
    assert rc == 0 and len(seen) == 1, seen
    prefix, kernels = seen[0]
    assert prefix == "vecu replay"
    assert set(progress.KERNELS_REPLAY + progress.KERNELS_ECU) <= set(kernels)
    assert main(["replay", str(tmp_path / "none.log"), "--out", str(tmp_path / "p")]) == 2
    assert len(seen) == 1
