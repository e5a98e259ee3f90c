"""The report's streaming parts give what the whole-run computation gives: the run read in
blocks (``rundata.stream_run``), BO carried from block to block (``openloop.OpenLoop``),
the metrics from running sums (``score.Scorer``) and the figures' bounded curves
(``envelope.Envelope``)."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.tools.cli import main
from vecu.tools.report import table
from vecu.tools.report.envelope import Envelope
from vecu.tools.report.openloop import OpenLoop, open_loop
from vecu.tools.report.rundata import KEYS, RunData, load_run, stream_run
from vecu.tools.report.score import Scorer, score
from vecu.tools.rig.embedded import SCORED_TRUTH


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    rc = main(["run", "--model", "twotrack", "--duration", "2.5", "--out", str(out),
               "--no-progress", "--no-report"])  # fmt: skip
    assert rc == 0
    return out


def _whole_and_blocks(path, monkeypatch, rows: int):
    monkeypatch.setattr(table, "BLOCK_ROWS", 10**6)
    whole = load_run(path)
    monkeypatch.setattr(table, "BLOCK_ROWS", rows)
    blocks = list(stream_run(path))
    return whole, blocks


@pytest.mark.parametrize("source", ["folder", "log"])
def test_blocks_join_to_the_whole_run(short_run, monkeypatch, source):
    path = short_run if source == "folder" else short_run / "traffic.log"
    whole, blocks = _whole_and_blocks(path, monkeypatch, 37)
    assert len(blocks) > 5 and max(b.t.size for b in blocks) <= 37
    joined = np.concatenate([b.t for b in blocks])
    np.testing.assert_array_equal(joined, whole.t)
    np.testing.assert_array_equal(np.concatenate([b.ws for b in blocks]), whole.ws)
    np.testing.assert_array_equal(np.concatenate([b.swa for b in blocks]), whole.swa)
    for k in KEYS:
        np.testing.assert_array_equal(np.concatenate([b.truth[k] for b in blocks]), whole.truth[k])
        np.testing.assert_array_equal(np.concatenate([b.est[k] for b in blocks]), whole.est[k])


def test_bo_in_blocks_is_bo_of_the_whole_run(short_run, monkeypatch):
    whole, blocks = _whole_and_blocks(short_run, monkeypatch, 23)
    ref = open_loop(whole, "cr_vehicle2")
    model = OpenLoop("cr_vehicle2")
    parts = [model.run(b) for b in blocks]
    for k in KEYS:
        np.testing.assert_array_equal(np.concatenate([p[k] for p in parts]), ref[k])


def _random_run(n: int, seed: int) -> tuple[dict, dict, np.ndarray]:
    rng = np.random.default_rng(seed)
    truth = {k: rng.normal(0.0, 800.0, n) for k in SCORED_TRUTH}
    est = {k: v + rng.normal(0.0, 30.0, n) for k, v in truth.items()}
    for k in ("vy", "fx_FL", "torque_RR"):  # estimates sent invalid now and then
        est[k][rng.random(n) < 0.1] = np.nan
    truth["fz_RL"][:] = np.nan  # a key never scored
    valid = (rng.random(n) < 0.8).astype(np.int8)
    valid[:7] = 0  # the yaw's start is not the first row
    return truth, est, valid


@pytest.mark.parametrize("block", [1, 13, 500, 10_000])
def test_scorer_in_blocks_is_the_score_of_the_whole(block):
    truth, est, valid = _random_run(2000, block)
    ref = score(truth, est, valid)
    s = Scorer()
    for i in range(0, 2000, block):
        sl = slice(i, i + block)
        s.add({k: v[sl] for k, v in truth.items()}, {k: v[sl] for k, v in est.items()}, valid[sl])
    got = s.result()
    assert list(got) == list(ref)
    for k, v in ref.items():
        assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


def test_scorer_of_no_valid_row_is_empty():
    truth, est, _ = _random_run(50, 0)
    s = Scorer()
    s.add(truth, est, np.zeros(50, np.int8))
    assert s.result() == {} == score(truth, est, np.zeros(50, np.int8))


@pytest.mark.parametrize("chunk", [1, 7, 100, 5000])
def test_envelope_keeps_a_short_run_exactly_and_bounds_a_long_one(chunk):
    rng = np.random.default_rng(chunk)
    n = 5000
    t = np.arange(n) * 0.01
    v = np.vstack([np.cumsum(rng.normal(size=n)), rng.normal(size=n)])
    v[1, 1234] = 50.0  # a spike
    v[0, 100:130] = np.nan  # a gap
    short = Envelope(2, bins=4096)
    small = Envelope(2, bins=64)
    for i in range(0, n, chunk):
        short.add(t[i : i + chunk], v[:, i : i + chunk])
        small.add(t[i : i + chunk], v[:, i : i + chunk])
    ts, ys = short.points(1)
    np.testing.assert_array_equal(ts, t)
    np.testing.assert_array_equal(ys, v[1])
    assert small.count <= 128 and small.width > 1
    for j in range(2):
        tp, yp = small.points(j)
        assert tp.size <= 2 * 129
        assert np.nanmax(yp) == np.nanmax(v[j]) and np.nanmin(yp) == np.nanmin(v[j])
        # every sample lies between its bin's minimum and maximum
        lo, hi = yp[0::2], yp[1::2]
        b = np.searchsorted(tp[0::2], t, side="right") - 1
        ok = np.isnan(v[j]) | ((v[j] >= lo[b]) & (v[j] <= hi[b]))
        assert ok.all()


def test_envelope_is_the_same_whatever_the_blocks():
    rng = np.random.default_rng(1)
    n = 3000
    t, v = np.arange(n) * 0.01, rng.normal(size=(3, n))
    a, b = Envelope(3, bins=50), Envelope(3, bins=50)
    a.add(t, v)
    for i in range(0, n, 17):
        b.add(t[i : i + 17], v[:, i : i + 17])
    for j in range(3):
        for x, y in zip(a.points(j), b.points(j), strict=True):
            np.testing.assert_array_equal(x, y)


def test_a_run_data_block_is_what_the_figures_take():
    n = 10
    z = np.zeros(n)
    block = RunData(z, np.ones(n, np.int8), {k: z for k in KEYS}, {k: z for k in KEYS}, z,
                    np.zeros((n, 4)))  # fmt: skip
    from vecu.tools.report.figures import Traces

    tr = Traces(bins=4)
    tr.add(block, {k: z for k in KEYS})
    t, y = tr.curve("vx", "ref", 1.0)
    assert t.size == y.size == 10
