"""Arguments that were taken as given (issue 23): a frame ID beyond 29 bits, a negative
bitrate, a flag of python-can that is neither True nor False, a CPU beyond the machine's, bus
options a command does not use; the numbers a few commands checked only after their work
began (or never); messages that did not name the option: each is one sentence, exit 2."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import DATA, LOG, one_sentence

FIXCAR = DATA / "replay"
LIVE = ["--duration", "0.05", "--interface", "virtual", "--channel", "bad-bus-args"]


@pytest.mark.parametrize("flt", ["0x99999999", "20000000", "-1", "+0A0", "0x", "1_0", " ", "0A0G"])
def test_a_filter_that_is_no_frame_id_is_one_sentence(vecu, flt):
    rc, out, err = vecu(["dump", LOG, "--filter", flt])
    assert rc == 2 and out == ""
    one_sentence(err, "--filter", repr(flt), "0x1FFFFFFF (29 bits)")


@pytest.mark.parametrize("flt", ["0x0A0", "0A0", "a0", "0x1FFFFFFF", "WHEEL_SPEED_FRONT"])
def test_a_filter_by_id_or_name_still_works(vecu, flt):
    rc, _, err = vecu(["dump", LOG, "--filter", flt, "--no-progress"])
    assert rc == 0, err


@pytest.mark.parametrize("cmd", [["dump", *LIVE], ["ecu", *LIVE], ["plant", "--duration", "0.05"]])
@pytest.mark.parametrize("bitrate", ["-5", "0", "999", "10000001", "1e12", "nan", "500k"])
def test_a_bitrate_out_of_range_is_one_sentence(vecu, cmd, bitrate):
    rc, _, err = vecu([*cmd, "--bitrate", bitrate])
    assert rc == 2
    line = one_sentence(err, "--bitrate", repr(bitrate))
    assert "[1000, 10000000]" in line


@pytest.mark.parametrize(
    ("opt", "needle"),
    [
        ("receive_own_messages=maybe", "must be True or False, got 'maybe'"),
        ("receive_own_messages=2", "must be True or False"),
        ("fd=0.5", "must be True or False"),
        ("bitrate=-5", "must be an integer in [1000, 10000000]"),
        ("data_bitrate=fast", "must be an integer in [1000, 20000000]"),
        ("rx queue=1", "is not a keyword name"),
        ("=1", "is not KEY=VALUE"),
    ],
)
def test_a_bus_opt_of_the_wrong_type_is_one_sentence(vecu, opt, needle):
    rc, _, err = vecu(["dump", *LIVE, "--bus-opt", opt])
    assert rc == 2
    one_sentence(err, "--bus-opt", needle)


@pytest.mark.parametrize("opt", ["receive_own_messages=True", "receive_own_messages=false",
                                 "receive_own_messages=1", "rx_queue_size=5"])  # fmt: skip
def test_a_bus_opt_of_the_right_type_opens_the_bus(vecu, opt):
    rc, _, err = vecu(["dump", *LIVE, "--bus-opt", opt])
    assert rc == 0, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["bench", "--quick", "--only", ""], "--only: name one or more sections"),
        (["bench", "--quick", "--only", " , "], "--only: name one or more sections"),
        (["campaign", "x.toml", "--workers", "0"], "--workers: must be an integer in [1, 256]"),
        (["campaign", "report", "x", "--worst", "0"], "--worst: must be an integer in [1, 1000]"),
        (["campaign", "x.toml", "--worst", "-3"], "--worst"),  # was ignored without report
        ([*["replay", FIXCAR / "fixcar.log", "--dbc", FIXCAR / "fixcar.dbc", "--mapping"],
          FIXCAR / "fixcar.toml", "--max-gap", "inf"], "--max-gap must be a positive number"),
        ([*["replay", FIXCAR / "fixcar.log", "--dbc", FIXCAR / "fixcar.dbc", "--mapping"],
          FIXCAR / "fixcar.toml", "--max-gap", "1e300"], "up to 1e+06"),
    ],
)  # fmt: skip
def test_numbers_checked_before_the_work(vecu, tmp_path, argv, needle, no_work):
    no_work("vecu.tools.bench.suite.run_all")
    rc, _, err = vecu(argv)
    assert rc == 2
    one_sentence(err, needle)


def test_a_refused_replay_is_one_sentence_despite_the_dbc_warnings(vecu, tmp_path):
    """fixcar.dbc has a broken message the mapping does not read (a warning): when the replay
    is refused later (no frame of the log is mapped) the error is the only line."""
    log = tmp_path / "other.log"
    log.write_text("(1.0) can0 123#00\n(1.01) can0 123#00\n")
    argv = ["replay", log, "--dbc", FIXCAR / "fixcar.dbc", "--mapping", FIXCAR / "fixcar.toml",
            "--out", tmp_path / "out"]  # fmt: skip
    rc, _, err = vecu(argv)
    assert rc == 2
    one_sentence(err, "other.log")
    rc, _, err = vecu([*argv[:1], FIXCAR / "fixcar.log", *argv[2:]])
    assert rc == 0 and "broken message the mapping does not read" in err  # still said


def test_a_channel_is_shown_printable(vecu):
    rc, _, err = vecu(["ecu", *LIVE[:4], "--channel", "\x1b[31mred"])
    assert rc == 0, err
    assert "\x1b" not in err and "\\x1b[31mred" in err


@pytest.mark.parametrize("cpu", ["10000000000000", "4096", "-1"])
def test_a_cpu_the_machine_lacks_is_one_sentence(vecu, cpu):
    rc, _, err = vecu(["ecu", *LIVE, "--cpu", cpu])
    assert rc == 2
    one_sentence(err, "--cpu", "must be a CPU number 0 ..")


REPLAY = ["replay", FIXCAR / "fixcar.log", "--dbc", FIXCAR / "fixcar.dbc", "--mapping",
          FIXCAR / "fixcar.toml"]  # fmt: skip


@pytest.mark.parametrize(
    "opt", [["--channel", "vcan0"], ["--bitrate", "500000"], ["--bus-opt", "fd=True"]]
)
def test_bus_options_of_an_offline_replay_are_refused(vecu, tmp_path, opt):
    """Offline no bus is opened: the option (or a bad --bus-config) would be ignored."""
    rc, _, err = vecu([*REPLAY, "--out", tmp_path / "o", *opt])
    assert rc == 2
    one_sentence(err, f"{opt[0]} goes with --realtime")


@pytest.mark.parametrize("cmd", [["dump", LOG], [*REPLAY, "--out", "OUT"]])
def test_a_log_output_of_an_unknown_kind_names_the_option(vecu, tmp_path, cmd):
    argv = [tmp_path / "o" if w == "OUT" else w for w in cmd]
    rc, _, err = vecu([*argv, "--log", tmp_path / "frames.x"])
    assert rc == 2
    one_sentence(err, "--log: cannot write a log as '.x'")
    assert not (tmp_path / "o").exists()


def test_an_unknown_vehicle_names_the_option(vecu, tmp_path):
    rc, _, err = vecu(["identify", "--vehicle", "7", "-o", tmp_path / "o.toml"])
    assert rc == 2
    one_sentence(err, "--vehicle", "unknown vehicle 7")


def test_a_refused_drive_calibration_is_one_sentence_despite_the_dbc_warnings(vecu, tmp_path):
    """identify --drive with another car's DBC (a broken message it does not read: a warning)
    and a log it cannot read: the error is the only line."""
    import propcases

    sheet = tmp_path / "sheet.toml"
    sheet.write_text(propcases.SHEET)
    log = tmp_path / "drive.log"
    log.write_text("(1.000000) can0 nanA0#00\n")  # not a frame ID: broken after 0 frames
    rc, _, err = vecu(["identify", "--drive", log, "--sheet", sheet, "--dbc",
                       FIXCAR / "fixcar.dbc", "--mapping", FIXCAR / "fixcar.toml",
                       "-o", tmp_path / "car.toml"])  # fmt: skip
    assert rc == 2
    one_sentence(err, "drive.log")
