"""The report of a ``vecu replay`` folder in memory bounded by design (issue 23): estimates.csv
read in blocks of ``table.BLOCK_ROWS`` rows, nothing of a block kept but the figures'
bounded curves (``envelope.Envelope``) and the quality's counts; ecu.log's input frames the
same way.

- structural: an instrumented reader counts the rows of every read of the CSV (none above
  a block, the whole table never joined) and the report's data holds no array that grows
  with the replay (the curves' bins are capped), while a short replay is kept sample by
  sample, exactly, and the quality shares count every cycle;
- measured: the traced peak of ``vecu report`` on two synthetic replay folders, one eight
  times as long as the other, in fresh processes (``memprobe.peak``), with small blocks and
  bins so that both span many of them; the longer may cost at most ``SLACK_MB`` more.
  Before the streaming, the whole table was held (twice, while it was joined).
"""

from __future__ import annotations

import os
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from memprobe import peak
from synthreplay import columns, replay_folder

from vecu.tools.cli import main
from vecu.tools.replay.runner import EST_KEYS
from vecu.tools.report import envelope, replayfigs, table
from vecu.tools.report.replaydata import INPUT_SIGNALS, load_replay
from vecu.tools.report.replayfigs import quality_shares

BLOCK, BINS = 64, 16  # small, so that a replay of a few thousand rows spans many of both


@pytest.fixture
def reads(monkeypatch) -> list[int]:
    """Rows of every block of estimates.csv turned into numbers; the whole table refused."""
    sizes: list[int] = []
    numbers = table._numbers

    def counted(path, head, rows, first):
        sizes.append(len(rows))
        return numbers(path, head, rows, first)

    def whole(*_a, **_k):
        raise AssertionError("the whole estimates.csv was read into one array")

    monkeypatch.setattr(table, "_numbers", counted)
    monkeypatch.setattr(table, "read_table", whole)
    monkeypatch.setattr(table, "BLOCK_ROWS", BLOCK)
    monkeypatch.setattr(envelope, "DEFAULT_BINS", BINS)
    return sizes


def _arrays(obj, seen=None) -> list[np.ndarray]:
    """Every numpy array reachable from ``obj``'s attributes, dicts and sequences."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return []
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return [obj]
    items = []
    if isinstance(obj, dict):
        items = list(obj.values())
    elif isinstance(obj, list | tuple):
        items = list(obj)
    elif hasattr(obj, "__dict__"):
        items = list(vars(obj).values())
    return [a for it in items for a in _arrays(it, seen)]


def test_a_long_replay_is_read_block_by_block_and_kept_bounded(tmp_path, reads):
    rows = 5000
    folder = replay_folder(tmp_path / "rep", rows, input_frames=700)
    whole = columns(folder)
    data = load_replay(folder)
    assert sum(reads) == rows and max(reads) <= BLOCK and len(reads) >= rows // BLOCK
    assert data.rows == rows and data.t_span == (0.0, (rows - 1) * 0.01)
    biggest = max(a.size for a in _arrays(data))
    assert biggest <= 4 * BINS * len(data.columns), biggest  # the bins, whatever the rows
    assert data.curves.width > 1 and data.curves.count <= 2 * BINS
    for col in ("est_vx", "est_fz_RR", "ref_speed"):  # every value within the drawn band
        t, y = data.curve(col)
        assert t.size <= 4 * BINS + 2
        assert np.nanmax(y) == np.nanmax(whole[col]) and np.nanmin(y) == np.nanmin(whole[col])
    for sig in ("WS_FL", "YAW_RATE", "SWA"):
        assert data.inputs[sig].env.count <= 2 * BINS and data.inputs[sig].env.samples == 700
    shares = quality_shares(data)  # from every cycle, not from the bins
    for k in EST_KEYS:
        q = whole[f"q_{k}"]
        want = {n: float(np.mean(q == c)) for c, n in enumerate(("valid", "degraded", "invalid"))}
        assert shares[k] == pytest.approx(want, abs=1e-12), k


def test_one_bad_cycle_stays_in_the_quality_figure_of_a_long_replay(tmp_path, reads, monkeypatch):
    folder = replay_folder(tmp_path / "rep", 4000)
    text = (folder / "estimates.csv").read_text().splitlines()
    head = text[0].split(",")
    j = head.index("q_vx")
    for i in range(1, len(text)):  # VALID everywhere but one cycle
        cells = text[i].split(",")
        cells[j] = "2" if i == 3001 else "0"
        text[i] = ",".join(cells)
    (folder / "estimates.csv").write_text("\n".join(text) + "\n")
    data = load_replay(folder)
    worst = data.worst(["vx"])[0]
    t = data.curves.bins(data.columns.index("q_vx"))[0]
    assert worst.size <= 2 * BINS + 1 and set(worst.tolist()) == {0, 2}
    b = int(np.flatnonzero(worst == 2)[0])
    assert t[b] <= 30.0 < (t[b + 1] if b + 1 < t.size else np.inf)  # row 3000: t = 30 s
    monkeypatch.setattr(replayfigs, "IMAGE_COLUMNS", 5)  # the image joins columns: still there
    fig = plt.figure()
    replayfigs._quality(data, fig)
    image = np.asarray(fig.axes[0].images[0].get_array())
    plt.close(fig)
    assert image.shape == (len(data.quality), 5) and sorted(image[0].tolist()) == [0, 0, 0, 0, 2]


def test_a_short_replay_is_kept_sample_by_sample(tmp_path, reads):
    rows = 2 * BINS  # the most the bins keep exactly
    folder = replay_folder(tmp_path / "rep", rows, input_frames=rows)
    whole = columns(folder)
    data = load_replay(folder)
    assert data.curves.width == 1
    for col in data.columns:
        t, y = data.curve(col)
        np.testing.assert_array_equal(t, whole["t"])
        np.testing.assert_array_equal(y, whole[col])
    t, y = data.inputs["AX"].points()
    assert t.size == rows and np.all(np.diff(t) > 0)


def test_the_report_of_a_long_replay_says_how_it_is_drawn(tmp_path, reads, capsys):
    folder = replay_folder(tmp_path / "rep", 3000, input_frames=300)
    assert main(["report", str(folder), "--no-progress", "--out", str(tmp_path / "r")]) == 0
    assert "wrote 6 figures" in capsys.readouterr().out
    md = (tmp_path / "r" / "report.md").read_text()
    assert "3000 ECU cycles" in md
    assert "drawn as its minimum and maximum, the quality image as the worst code of each" in md
    q = columns(folder)["q_vx"]
    row = "| est_vx | " + " | ".join(f"{100 * np.mean(q == c):.1f}" for c in range(3)) + " |"
    assert row in md


# --- measured: the peak does not grow with the replay's length -------------------------------

# [MB] the longer folder may cost this much more: matplotlib's resampling of the quality image
# costs 12-20 MB with the bins' count (display-sized, not the replay's). Measured: 20.1 MB
# (10 k rows), 12.1 MB (80 k); before the streaming 53.7 and 222.6 MB.
SLACK_MB = 10.0
BOUND_MB = 60.0  # [MB] and neither more than this
SMALL = (
    "from vecu.tools.report import table as t; from vecu.tools.report import envelope as e\n"
    "t.BLOCK_ROWS = 256\ne.DEFAULT_BINS = 128\n"
)


@pytest.mark.slow
def test_the_peak_of_a_replay_report_does_not_grow_with_its_length(tmp_path):
    peaks = []
    small = replay_folder(tmp_path / "small", 2000, input_frames=1000)  # binned: the notes
    for rows in (10_000, 80_000):
        folder = replay_folder(tmp_path / f"rep{rows}", rows, input_frames=rows // 10)
        warm = ["report", str(small), "--no-progress", "--out", str(tmp_path / f"warm{rows}")]
        r = peak(["report", folder, "--no-progress", "--out", tmp_path / f"out{rows}"],
                 warm, SMALL)  # fmt: skip
        assert r["warm_rc"] == 0 and r["rc"] == 0, r["err"]
        assert "Traceback" not in r["err"], r["err"]
        peaks.append(r["peak_mb"])
    print(f"replay report: peak {peaks[0]:.1f} MB (10 k rows), {peaks[1]:.1f} MB (80 k rows)")
    assert peaks[1] < BOUND_MB, peaks
    assert peaks[1] < peaks[0] + SLACK_MB, peaks


def test_every_input_signal_has_its_curve(tmp_path, reads):
    folder = replay_folder(tmp_path / "rep", 100, input_frames=100)
    data = load_replay(folder)
    assert sorted(data.inputs) == sorted(s for sigs in INPUT_SIGNALS.values() for s in sigs)
