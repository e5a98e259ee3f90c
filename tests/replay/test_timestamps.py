"""Logs with broken time: segments, reordering, no traceback, nothing unbounded."""

from __future__ import annotations

import csv
import json

import can
import numpy as np
import pytest

from vecu.tools.cli.errors import UserError
from vecu.tools.replay.timeline import Timeline


def _shift(lines: list[str], start: int, dt: float) -> list[str]:
    out = list(lines[:start])
    for x in lines[start:]:
        i = x.index(")")
        out.append(f"({float(x[1:i]) + dt:.6f}{x[i:]}")
    return out


def _stamp(line: str, ts: str) -> str:
    return f"({ts}{line[line.index(')') :]}"


def _doc(fixcar) -> dict:
    return json.loads((fixcar.tmp / "out" / "summary.json").read_text())


def _col(fixcar, key: str) -> np.ndarray:
    with (fixcar.tmp / "out" / "estimates.csv").open() as f:
        return np.array([float(r[key]) for r in csv.DictReader(f)])


def test_a_huge_gap_splits_the_log_and_costs_nothing(fixcar, capsys):
    lines = fixcar.lines()
    half = len(lines) // 2
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(_shift(lines, half, 1e6)))
    assert rc == 0, err
    doc = _doc(fixcar)
    segs = doc["segments"]
    assert segs["count"] == 2 and segs["gaps"] == 1
    assert segs["list"][1]["reason"] == "gap" and segs["list"][1]["jump_s"] > 9.9e5
    assert doc["cycles"] < 610  # the 6 s of log, not 1e8 cycles of silence
    assert "splits into 2 segments" in err
    seg = _col(fixcar, "segment")
    assert seg[0] == 0 and seg[-1] == 1
    # the ECU was re-initialised: the second segment starts invalid again, then recovers
    valid = _col(fixcar, "valid")
    first = int(np.argmax(seg == 1))
    assert valid[first] == 0 and valid[-1] == 1


def test_max_gap_option(fixcar, capsys):
    lines = fixcar.lines()
    shifted = fixcar.log_with(_shift(lines, len(lines) // 2, 2.0))
    assert fixcar.replay(capsys, log=shifted)[0] == 0
    assert _doc(fixcar)["segments"]["count"] == 1  # 2 s < the default 3 s: run through
    assert fixcar.replay(capsys, "--max-gap", "1", log=shifted)[0] == 0
    assert _doc(fixcar)["segments"]["count"] == 2
    rc, _out, err = fixcar.replay(capsys, "--max-gap", "nan", log=shifted)
    assert rc == 2 and "--max-gap must be a positive number" in fixcar.one_sentence(err)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e300"])
def test_non_finite_or_absurd_timestamps_are_survived(fixcar, capsys, bad):
    lines = fixcar.lines()
    lines[700] = _stamp(lines[700], bad)
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(lines))
    assert rc == 0, err
    assert "Traceback" not in err
    segs = _doc(fixcar)["segments"]
    assert segs["count"] >= 2
    if bad == "1e300":
        assert [s["reason"] for s in segs["list"]] == ["start", "gap", "backward"]
    else:
        assert segs["frames_nonfinite_time"] == 1
        assert [s["reason"] for s in segs["list"]] == ["start", "non-finite"]


def test_a_reversed_log_is_refused(fixcar, capsys):
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(fixcar.lines()[::-1]))
    assert rc == 2
    assert "is not in time order (reversed or shuffled); sort it" in fixcar.one_sentence(err)


def test_a_shuffled_log_is_refused(fixcar, capsys):
    lines = fixcar.lines()
    rng = np.random.default_rng(1)
    shuffled = [lines[i] for i in rng.permutation(len(lines))]
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(shuffled))
    assert rc == 2 and "not in time order" in fixcar.one_sentence(err)


def test_frames_late_by_a_few_ms_are_sorted_back(fixcar, capsys):
    assert fixcar.replay(capsys)[0] == 0
    ref = _col(fixcar, "est_vx")
    lines = fixcar.lines()
    swapped = list(lines)
    t = [float(x[1 : x.index(")")]) for x in lines]
    for i in range(0, len(lines) - 1, 2):  # neighbours up to 3 ms apart, written out of order
        if t[i + 1] - t[i] < 0.003:
            swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(swapped))
    assert rc == 0, err
    doc = _doc(fixcar)
    assert doc["segments"]["count"] == 1 and doc["segments"]["frames_reordered"] > 300
    assert "out of time order by a few ms and sorted" in err
    np.testing.assert_array_equal(_col(fixcar, "est_vx"), ref)  # as if never swapped


def test_a_backward_jump_starts_a_segment(fixcar, capsys):
    lines = fixcar.lines()
    # a second of the log recorded again after the end (a logger restarted)
    again = _shift(lines[:400], 0, 0.0)
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(lines + again))
    assert rc == 0, err
    segs = _doc(fixcar)["segments"]
    assert [s["reason"] for s in segs["list"]] == ["start", "backward"]
    assert segs["list"][1]["jump_s"] < -5.0


def _msg(t: float) -> can.Message:
    return can.Message(timestamp=t, arbitration_id=0x1, data=b"")


def test_timeline_holds_only_the_reordering_window():
    tl = Timeline(max_gap_s=1.0, reorder_s=0.005)
    stamps = [0.0, 0.010, 0.008, 0.020, 0.030, 0.5, 2.0, 2.001]
    out = list(tl.frames(_msg(t) for t in stamps))
    assert [seg for seg, _t, _m in out] == [0, 0, 0, 0, 0, 0, 1, 1]
    assert [t for _s, t, _m in out[:5]] == [0, 8_000_000, 10_000_000, 20_000_000, 30_000_000]
    assert tl.reordered == 1 and tl.gaps == 1
    with pytest.raises(UserError, match="not in time order"):
        list(Timeline().frames(_msg(1000.0 - 0.01 * i) for i in range(300)))
