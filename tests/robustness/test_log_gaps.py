"""Logs with gaps and bad timestamps, and cut or broken log files: bounded memory, one
sentence or a stated warning (issue 23, "memory bounded by design").

A gap longer than ``tools.replay.timeline.DEFAULT_MAX_GAP_S`` is a new segment: ``vecu
replay`` re-initialises the ECU there and goes on (a warning), ``vecu dump`` shows the frames
as they are; ``vecu report`` of a log and ``vecu identify --log`` need one continuous
recording and refuse it with one sentence naming the frame. No command allocates anything
spanning the gap: each call of a log with a 1e6 s and a 1e9 s gap is measured in a fresh
process (``badlogs.measured``: traced peak under 200 MB, an answer in seconds).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from badlogs import ROOT, edit_times, frames_in, measured
from robust_helpers import one_sentence

PEAK_MB = 200.0  # [MB] of traced memory for a command on a log with a huge gap
ANSWER_S = 30.0  # [s] generous: the box is shared (the answers take well under 2 s)


@pytest.fixture(scope="session")
def run_log(tmp_path_factory) -> Path:
    """One second of our bus with truth (about 2200 frames), candump -L, made once."""
    out = tmp_path_factory.mktemp("gaprun") / "run"
    subprocess.run(
        [sys.executable, "-m", "vecu.tools.cli", "run", "--duration", "1", "--no-report",
         "--no-progress", "--out", str(out)],
        cwd=ROOT, check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    return out / "traffic.log"


def _gap_log(run_log: Path, folder: Path, gap_s: float) -> tuple[Path, int]:
    """The run's log with ``gap_s`` of silence before its second half; the 1-based number
    of the first frame after the gap."""
    half = frames_in(run_log) // 2
    log = edit_times(run_log, folder / f"gap{gap_s:g}.log",
                     lambda i, t: t + gap_s if i >= half else t)  # fmt: skip
    return log, half + 1


def _warm(cmd: str, run_log: Path, tmp: Path) -> list[str]:
    """The same command on the good log: imports and numba caches before the measurement."""
    return {
        "replay": ["replay", run_log, "--out", tmp / "warm"],
        "report": ["report", run_log, "--out", tmp / "warm", "--no-progress"],
        "identify": ["identify", "--log", run_log, "--base", "cr_vehicle2", "--no-test",
                     "-o", tmp / "warm.toml"],
        "dump": ["dump", run_log, "-q", "--no-progress"],
    }[cmd]  # fmt: skip


def _call(cmd: str, log: Path, tmp: Path) -> list:
    return {
        "replay": ["replay", log, "--out", tmp / "out"],
        "report": ["report", log, "--out", tmp / "out", "--no-progress"],
        "identify": ["identify", "--log", log, "--base", "cr_vehicle2", "--no-test",
                     "-o", tmp / "out.toml"],
        "dump": ["dump", log, "-q", "--log", tmp / "copy.log", "--no-progress"],
    }[cmd]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    ("cmd", "gap_s"),  # every command at 1e6 s (the case), the streaming ones at 1e9
    [("replay", 1e6), ("report", 1e6), ("identify", 1e6), ("dump", 1e6), ("replay", 1e9),
     ("dump", 1e9)],
)  # fmt: skip
def test_a_huge_gap_costs_no_memory(run_log, tmp_path, cmd, gap_s):
    log, first = _gap_log(run_log, tmp_path, gap_s)
    r = measured([str(a) for a in _warm(cmd, run_log, tmp_path)], _call(cmd, log, tmp_path),
                 tmp_path)  # fmt: skip
    assert "Traceback" not in r["err"], r["err"]
    assert r["peak_mb"] < PEAK_MB, r
    assert r["wall_s"] < ANSWER_S, r
    if cmd in ("report", "identify"):  # one continuous run needed: refused, the frame named
        assert r["rc"] == 2, r
        one_sentence(r["err"].splitlines()[-1], f"frame {first} ", f"{gap_s:.3g} s after",
                     "a gap longer than 3 s")  # fmt: skip
    else:
        assert r["rc"] == 0, r
    if cmd == "replay":
        assert "splits into 2 segments (1 gaps > 3 s" in r["err"]
    if cmd == "dump":
        assert frames_in(tmp_path / "copy.log") == frames_in(log)


# --- timestamps that are not times, time standing still or going back ---------------------


def _bad(run_log: Path, folder: Path, kind: str) -> Path:
    n = frames_in(run_log)
    stamps = {
        "nan": lambda i, t: "nan" if i == 500 else t,
        "zero": lambda i, t: 0.0,
        "back": lambda i, t: t - 100.0 if i >= n // 2 else t,
        "negative": lambda i, t: t - 1e9 - 0.5,  # times before 0 s: times like any other
    }[kind]
    return edit_times(run_log, folder / f"{kind}.log", stamps)


@pytest.mark.parametrize("cmd", ["report", "identify"])
@pytest.mark.parametrize(
    ("kind", "needle"),
    [
        ("nan", "frame 501 has the timestamp nan (not a time)"),
        ("back", "100 s before the frame before it (time going back)"),
        ("zero", "frames 1 to 201 all have the timestamp 0.000000 s"),
    ],
)
def test_continuous_readers_name_the_first_bad_frame(vecu, run_log, tmp_path, cmd, kind, needle):
    log = _bad(run_log, tmp_path, kind)
    rc, _, err = vecu(_call(cmd, log, tmp_path))
    assert rc == 2
    one_sentence(err, needle)


def test_replay_refuses_time_standing_still_and_splits_the_rest(vecu, run_log, tmp_path):
    rc, _, err = vecu(["replay", _bad(run_log, tmp_path, "zero"), "--out", tmp_path / "z"])
    assert rc == 2
    one_sentence(err, "frames 1 to 201 all have the timestamp 0.000000 s", "stands still")
    for kind, what in (("nan", "1 frames with a non-finite timestamp"),
                       ("back", "1 backward jumps")):  # fmt: skip
        rc, _, err = vecu(["replay", _bad(run_log, tmp_path, kind), "--out", tmp_path / kind])
        assert rc == 0, err
        assert "splits into 2 segments" in err and what in err


def test_negative_timestamps_are_times(vecu, run_log, tmp_path):
    rc, out, err = vecu(["replay", _bad(run_log, tmp_path, "negative"), "--out", tmp_path / "n"])
    assert rc == 0, err
    assert "segments" not in out + err


def test_dump_warns_of_time_standing_still(vecu, run_log, tmp_path):
    rc, _, err = vecu(["dump", _bad(run_log, tmp_path, "zero"), "-q", "--no-progress"])
    assert rc == 0
    one_sentence(err, f"all {frames_in(run_log)} frames", "time stands still")


# --- log files cut short or broken ---------------------------------------------------------


@pytest.fixture(scope="session")
def binary_logs(run_log, tmp_path_factory) -> dict[str, Path]:
    """The run's log as .asc and .blf, each also cut in the middle, and a .blf with 40
    flipped bytes in its (zlib-compressed) container."""
    folder = tmp_path_factory.mktemp("cutlogs")
    out = {}
    for suffix in (".asc", ".blf"):
        whole = folder / f"whole{suffix}"
        subprocess.run([sys.executable, "-m", "vecu.tools.cli", "dump", str(run_log), "-q",
                        "--no-progress", "--log", str(whole)],
                       cwd=ROOT, check=True, capture_output=True, timeout=120)  # fmt: skip
        data = whole.read_bytes()
        cut = folder / f"cut{suffix}"
        cut.write_bytes(data[: len(data) // 2 + 7])
        out[suffix], out[f"cut{suffix}"] = whole, cut
    data = bytearray(out[".blf"].read_bytes())
    for i in range(len(data) // 2, len(data) // 2 + 40):
        data[i] ^= 0xFF
    flipped = folder / "flipped.blf"
    flipped.write_bytes(bytes(data))
    out["flipped.blf"] = flipped
    return out


@pytest.mark.parametrize("which", ["cut.asc", "cut.blf"])
def test_a_cut_log_is_read_to_its_cut_with_a_warning(vecu, binary_logs, tmp_path, which):
    log = binary_logs[which]
    rc, _, err = vecu(["dump", log, "-q", "--no-progress", "--log", tmp_path / "copy.log"])
    assert rc == 0
    line = one_sentence(err, "is truncated", "log truncated after")
    n = int(line.rsplit("after ", 1)[1].split()[0])
    assert 0 < n < frames_in(binary_logs[".asc"]) and n == frames_in(tmp_path / "copy.log")
    rc, _, err = vecu(["replay", log, "--out", tmp_path / "r"])
    assert rc == 0, err
    assert f"log truncated after {n} frames" in err
    rc, _, err = vecu(["dump", binary_logs[which.removeprefix("cut")], "-q", "--no-progress"])
    assert rc == 0 and err == ""  # the whole file: no warning


@pytest.mark.parametrize("cmd", ["dump", "replay", "report", "identify"])
def test_flipped_bytes_in_a_blf_are_one_sentence(vecu, binary_logs, tmp_path, cmd):
    rc, _, err = vecu(_call(cmd, binary_logs["flipped.blf"], tmp_path))
    assert rc == 2
    one_sentence(err, "is broken after", "frames", "incorrect data check")


def test_cycles_never_span_a_gap(run_log, tmp_path):
    """The grouping itself: a gap in the middle of a cycle stream is refused before any
    cycle of it is made (the old grouping made 10^8 empty cycles of a 1e6 s gap)."""
    from vecu.tools.cli.errors import UserError
    from vecu.tools.inspect.logio import read_log
    from vecu.tools.replay.cycles import continuous_cycles

    log, first = _gap_log(run_log, tmp_path, 1e6)
    made = 0
    with pytest.raises(UserError, match=f"frame {first} "):
        for _ in continuous_cycles(read_log(log), "the log", "one run"):
            made += 1
    assert made <= 52  # the first half's cycles, nothing more
