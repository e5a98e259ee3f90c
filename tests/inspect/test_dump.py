"""`vecu dump`: the fixture log decoded line by line, filters, the table, live mode, errors."""

from __future__ import annotations

import gzip
import shutil
import threading
import time
from pathlib import Path

import can
import pytest

from vecu.tools.cli import main
from vecu.tools.inspect.decoder import FrameDecoder
from vecu.tools.inspect.table import MonitorTable

DATA = Path(__file__).resolve().parents[1] / "data" / "inspect"
FIXTURE = DATA / "frames.log"


def _frames() -> list[can.Message]:
    with can.LogReader(str(FIXTURE)) as reader:
        return list(reader)


def test_dump_of_known_log_matches_expected(capsys):
    assert main(["dump", str(FIXTURE)]) == 0
    out = capsys.readouterr().out
    assert out == (DATA / "expected_dump.txt").read_text()
    lines = out.splitlines()
    # the behaviour the expected file pins down, spelled out
    assert "e2e=ERROR" in lines[4] and "WHEEL_SPEED_FRONT" in lines[4]  # the flipped bit
    assert "e2e=REPEATED" in lines[5]
    assert "VX=invalid" in lines[7]
    assert lines[8] == "(0.080000) vcan0 123#0102"  # unknown ID: the candump part only
    assert all(line.startswith(f"({0.01 * i:.6f}) vcan0 ") for i, line in enumerate(lines))


@pytest.mark.parametrize("flt", ["WHEEL_SPEED_FRONT", "0x0A0", "0A0"])
def test_filter_by_name_or_id(capsys, flt):
    assert main(["dump", str(FIXTURE), "--filter", flt]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and all(" 0A0#" in line for line in lines)


def test_count_and_duration_bound_a_log(capsys):
    assert main(["dump", str(FIXTURE), "--count", "2"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 2
    assert main(["dump", str(FIXTURE), "--duration", "0.025"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 3


def test_table_renders_latest_values_rates_and_e2e_state():
    dec = FrameDecoder()
    table = MonitorTable()
    for msg in _frames():
        table.update(msg, dec.decode(msg, round(msg.timestamp * 1e9)))
    text = table.render("test")
    lines = text.splitlines()
    assert lines[0] == "test: 9 frames, 5 IDs"
    row = next(line for line in lines if "WHEEL_SPEED_FRONT" in line)
    # 4 frames over 0.05 s -> 60 Hz; the last verdict REPEATED; two frames failed the check
    assert row.split() == ["0A0", "WHEEL_SPEED_FRONT", "4", "60.0", "REPEATED", "VALID", "2"]
    # latest values: the repeated frame's, not the corrupted one's
    assert any(line.split() == ["WS_FL", "56.4", "rad/s"] for line in lines)
    assert any(line.split() == ["VX", "invalid"] for line in lines)
    assert any(line.split()[:2] == ["123", "?"] for line in lines)


def test_table_of_a_log_is_printed_once(capsys):
    assert main(["dump", str(FIXTURE), "--table"]) == 0
    out = capsys.readouterr().out
    assert out.count("frames, 5 IDs") == 1 and "\x1b[2J" not in out


def test_live_from_a_virtual_bus(capsys, virtual_channel):
    sender = can.Bus(interface="virtual", channel=virtual_channel)
    frames = _frames()[:3]
    stop = threading.Event()

    def send():
        while not stop.is_set():
            for m in frames:
                sender.send(m)
            time.sleep(0.02)

    th = threading.Thread(target=send, daemon=True)
    th.start()
    try:
        rc = main(
            ["dump", "--interface", "virtual", "--channel", virtual_channel, "--count", "5",
             "--duration", "5"]
        )  # fmt: skip
    finally:
        stop.set()
        th.join()
        sender.shutdown()
    assert rc == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 5
    assert all("WHEEL_SPEED_FRONT" in x or "IMU_ACCEL_YAW" in x for x in lines)


def test_live_table_refreshes_with_ansi_clear(capsys, virtual_channel):
    assert main(
        ["dump", "--interface", "virtual", "--channel", virtual_channel, "--table",
         "--duration", "0.3"]
    ) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert out.startswith("\x1b[2J\x1b[H") and out.count("\x1b[2J") >= 2


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["/tmp/does-not-matter.xyz"], "is not a log format python-can reads"),
        (["/tmp/vecu-no-such-log.log"], "does not exist"),
        ([str(FIXTURE), "--filter", "NO_SUCH_MESSAGE"], "neither a message"),
        ([str(FIXTURE), "--log", "/tmp/out.txt"], "cannot write a log"),
        ([str(FIXTURE), "--count", "0"], "--count: must be an integer >= 1"),
    ],
)
def test_user_mistakes_are_one_sentence(capsys, args, needle):
    assert main(["dump", *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_empty_log_is_an_error(tmp_path, capsys):
    empty = tmp_path / "empty.log"
    empty.write_text("")
    assert main(["dump", str(empty)]) == 2
    assert "holds no CAN frames" in capsys.readouterr().err


# the repository's trimmed copy of the Subaru log (SOURCE.md there), as the replay tests use
SUBARU = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"


def test_dump_with_a_users_dbc_has_no_e2e_verdicts(tmp_path, capsys):
    log, db = tmp_path / "can_sample.log", SUBARU / "sample_can_spec.dbc"
    with gzip.open(SUBARU / "can_sample.log.gz", "rb") as src, log.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    args = ["dump", str(log), "--dbc", str(db), "--filter", "ID_D0", "--count", "2"]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and all(" 0D0#" in x and "ID_D0" in x for x in lines)
    assert "STEER_ANGLE=-8.8 deg" in lines[0] and not any("e2e=" in x for x in lines)
