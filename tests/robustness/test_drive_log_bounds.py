"""``vecu identify --drive`` reads its logs bounded by design, and bad timestamps are one
sentence (issue 23): at most ``logsource.MAX_LOG_S`` of a drive (as ``identify --log``) is
read, the reading stops there with a warning naming where; a log of our bus must be one
continuous recording (a gap, time going back, a NaN or standing-still timestamp of any frame
is one sentence naming the frame by its number in the file); another car's log is split
into segments as the replay splits it, its limit counts recording (a gap costs nothing), and
a log of too many segments or of no time at all is one sentence.

The limits are made small for the tests (the same code, other constants); the frames read
are counted by an instrumented ``read_log``. The measured test runs the command on two
logs, one eight times as long as the other, in fresh processes (``memprobe.peak``).
"""

from __future__ import annotations

import logging
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import test_log_memory
from badlogs import edit_times, frames_in
from memprobe import peak, tiled
from robust_helpers import DATA, one_sentence

from vecu.tools.cli.errors import UserError
from vecu.tools.identify import logsource
from vecu.tools.identify.drive import source
from vecu.tools.inspect import logio

FIX = DATA / "replay"
base_log = test_log_memory.base_log  # fixture: the calibration drive of our bus (14 s), truth on
SHEET = """\
name = "cr2_sheet"
mass = 1120.0
front_axle_mass = 620.0
rear_axle_mass = 500.0
cg_height = 0.63
wheelbase = 2.579
track_front = 1.387
track_rear = 1.364
rolling_radius = 0.344
drive = "RWD"
steering_ratio = 16.0
"""


@pytest.fixture
def counted(monkeypatch) -> list:
    """The ``LogFrames`` of every log opened (``.count``: frames read from it)."""
    opened = []
    read_log = logio.read_log

    def counting(path, fast=False):
        frames = read_log(path, fast)
        opened.append(frames)
        return frames

    monkeypatch.setattr(logio, "read_log", counting)
    return opened


def _foreign():
    from vecu.tools.mapping.setup import load_foreign

    return load_foreign(str(FIX / "fixcar.toml"), FIX / "fixcar.dbc", "cr_vehicle2")


def test_an_own_drive_longer_than_the_limit_is_cut_with_a_warning(
    base_log, monkeypatch, counted, caplog
):
    monkeypatch.setattr(logsource, "MAX_LOG_S", 5.0)
    with caplog.at_level(logging.WARNING):
        d = source.read_own_log(base_log)
    assert len(d) == 501 and d.t[-1] == pytest.approx(5.0)
    assert "is longer than 5 s: the drive calibration reads its first 5 s (cycles 0 to 500)" in (
        caplog.text
    )
    assert counted[0].count < 0.4 * frames_in(base_log)  # 5 s of 14: the rest never read
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        d = source.read_own_log(base_log, duration=3.0)  # asked for less: no warning
    assert len(d) == 301 and "longer than" not in caplog.text


def test_another_cars_drive_longer_than_the_limit_is_cut_with_a_warning(
    monkeypatch, counted, caplog
):
    monkeypatch.setattr(logsource, "MAX_LOG_S", 2.0)
    log = FIX / "fixcar.log"  # 6 s
    with caplog.at_level(logging.WARNING):
        d = source.read_foreign_log(log, _foreign(), None)
    assert len(d) <= 203 and np.nanmax(d.t) <= 2.02  # a cycle's edges: 2 rows more at most
    assert "is longer than 2 s: the drive calibration reads its first 2 s (its first" in caplog.text
    assert counted[0].count < 0.4 * frames_in(log)


def test_a_gap_costs_another_cars_drive_nothing_of_its_limit(tmp_path, monkeypatch, caplog):
    """1e6 s of silence in the middle (a new segment): the limit counts recording only."""
    monkeypatch.setattr(logsource, "MAX_LOG_S", 4.0)
    src = FIX / "fixcar.log"
    half = frames_in(src) // 2
    log = edit_times(src, tmp_path / "gap.log", lambda i, t: t + 1e6 if i >= half else t)
    with caplog.at_level(logging.WARNING):
        d = source.read_foreign_log(log, _foreign(), None)
    rows = np.isfinite(d.t)
    assert np.count_nonzero(rows) <= 4.0 / 0.01 + 4  # ~3 s before the gap, ~1 s after it
    assert np.nanmax(d.t) > 1e6  # read on after the gap
    assert np.count_nonzero(np.isnan(d.t)) == 1  # the break between the segments
    assert "reads its first 4 s" in caplog.text


def test_a_drive_of_too_many_segments_is_one_sentence(tmp_path, monkeypatch, vecu):
    monkeypatch.setattr(source, "MAX_SEGMENTS", 10)
    log = edit_times(FIX / "fixcar.log", tmp_path / "holes.log",
                     lambda i, t: "nan" if i % 40 == 39 else t)  # fmt: skip
    (tmp_path / "sheet.toml").write_text(SHEET)
    rc, _, err = vecu(["identify", "--drive", log, "--sheet", tmp_path / "sheet.toml", "--dbc",
                       FIX / "fixcar.dbc", "--mapping", FIX / "fixcar.toml",
                       "-o", tmp_path / "car.toml"])  # fmt: skip
    assert rc == 2
    one_sentence(err, str(log), "breaks into more than 10 segments", "it is not one drive")
    assert not (tmp_path / "car.toml").exists()


OWN_BAD = {  # kind: (timestamp of frame i of n, what the sentence says)
    "gap": (lambda n: lambda i, t: t + 1e6 if i >= n // 2 else t, "1e+06 s after"),
    "back": (lambda n: lambda i, t: t - 100.0 if i >= n // 2 else t, "100 s before"),
    "nan": (lambda n: lambda i, t: "nan" if i == 500 else t, "has the timestamp nan"),
    "zero": (lambda n: lambda i, t: 0.0, "frames 1 to 201 all have the timestamp 0.000000 s"),
}


@pytest.mark.parametrize("kind", list(OWN_BAD))
def test_bad_timestamps_of_our_bus_name_the_frame_of_the_file(base_log, tmp_path, vecu, kind):
    """Frames are numbered as in the file (truth frames included: frame 501 is a truth frame,
    whose payload the calibration never reads but whose time is the log's)."""
    n = frames_in(base_log)
    stamp, needle = OWN_BAD[kind]
    log = edit_times(base_log, tmp_path / f"{kind}.log", stamp(n))
    (tmp_path / "sheet.toml").write_text(SHEET)
    rc, _, err = vecu(["identify", "--drive", log, "--sheet", tmp_path / "sheet.toml",
                       "-o", tmp_path / "car.toml"])  # fmt: skip
    assert rc == 2
    where = {"gap": f"frame {n // 2 + 1} ", "back": f"frame {n // 2 + 1} ", "nan": "frame 501 "}
    one_sentence(err, f"the log {log}", needle, where.get(kind, ""))
    assert not (tmp_path / "car.toml").exists()


@pytest.mark.parametrize(
    ("kind", "needle"),
    [("zero", "all have the timestamp 0.000000 s"), ("nan", "has a timestamp that is a time")],
)
def test_another_cars_log_without_time_is_one_sentence_naming_it(tmp_path, vecu, kind, needle):
    stamp = {"zero": lambda i, t: 0.0, "nan": lambda i, t: "nan"}[kind]
    log = edit_times(FIX / "fixcar.log", tmp_path / f"{kind}.log", stamp)
    (tmp_path / "sheet.toml").write_text(SHEET)
    rc, _, err = vecu(["identify", "--drive", log, "--sheet", tmp_path / "sheet.toml", "--dbc",
                       FIX / "fixcar.dbc", "--mapping", FIX / "fixcar.toml",
                       "-o", tmp_path / "car.toml"])  # fmt: skip
    assert rc == 2
    one_sentence(err, str(log), needle)


def test_the_bounded_stream_passes_every_frame_it_does_not_cut():
    """``Bounded`` below its limit: the frames as read, in file order, NaN ones included."""

    class F:
        def __init__(self, t):
            self.timestamp, self.arbitration_id, self.is_extended_id = t, 0x10, False

    times = [0.0, 0.01, 0.009, float("nan"), 0.02, 10.0, 10.01, 9.0, 9.01]
    frames = [F(t) for t in times]
    b = source.Bounded(frames, 100.0, "the log x")
    assert list(b) == frames and b.cut is None
    b = source.Bounded([F(k * 0.01) for k in range(1000)], 1.0, "the log x")
    assert len(list(b)) == 101 and b.cut == "its first 101 frames, to t = 1.010000 s"
    frames = [F(t) for t in (0.0, 2.0, 4.0, 100.0, 101.0, 101.4, 102.0)]  # 4 s, gap, 1.4 s
    b = source.Bounded(frames, 5.5, "the log x")
    assert list(b) == frames[:6] and b.cut == "its first 6 frames, to t = 102.000000 s"
    with pytest.raises(UserError, match="all have the timestamp"):
        list(source.Bounded([F(0.0) for _ in range(300)], 1.0, "the log x"))


# --- measured: the peak does not grow with the drive's length --------------------------------

SLACK_MB = 4.0  # [MB] the longer drive may cost this much more
# the first 13 s: within the first copy of the 14 s drive (a copy's start is a jump of every
# state, which no calibration fits)
SMALL = "from vecu.tools.identify import logsource as s\ns.MAX_LOG_S = 13.0\n"


@pytest.mark.slow
def test_the_peak_of_a_drive_calibration_does_not_grow_with_the_log(base_log, tmp_path):
    """No warm-up call: both processes pay the same imports and caches."""
    (tmp_path / "sheet.toml").write_text(SHEET)
    peaks = []
    for seconds in (28.0, 224.0):
        log = tiled(base_log, tmp_path / f"long{seconds:g}.log", seconds)
        out = tmp_path / f"out{seconds:g}.toml"
        argv = ["identify", "--drive", log, "--sheet", tmp_path / "sheet.toml", "-o", out]
        r = peak([*argv, "--accept-mismatch"], None, SMALL)
        assert r["rc"] == 0, r["err"]
        assert "Traceback" not in r["err"], r["err"]
        assert "the drive calibration reads its first 13 s (cycles 0 to 1300)" in r["err"]
        peaks.append(r["peak_mb"])
    print(f"identify --drive: peak {peaks[0]:.1f} MB (28 s), {peaks[1]:.1f} MB (224 s)")
    assert peaks[1] < peaks[0] + SLACK_MB, peaks
