"""Fleet replay on the LocalCluster: logs of vecu run (scored against their truth frames, as
vecu replay of each log alone), a broken log (its row has the error, the rest goes on),
resume, and one real car's log with its mapping (no truth there: metrics null)."""

from __future__ import annotations

import contextlib
import gzip
import io
import json
import math
import shutil
from pathlib import Path

import pytest

from tests.campaign.conftest import write_spec
from vecu.tools.campaign.engine import execute
from vecu.tools.campaign.spec import load_spec
from vecu.tools.campaign.store import ResultStore, read_rows
from vecu.tools.cli import main

SUBARU = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"
# three short runs of our own bus (truth frames on): scenario, seed, mode
RUNS = (("step_steer", 1, "ekf"), ("paper_braking_in_turn", 2, "paper"),
        ("sine_with_dwell", 3, "ekf"))  # fmt: skip
# half a step of the truth DBC's signal behind each metric (the log's truth is quantised):
# vx 0.01 m/s, vy 0.001 m/s, yaw rate 2e-4 rad/s, angles 1e-4 rad (yaw shifted to its first
# valid row: twice), forces 5 N, torques 2 N m
HALF_LSB = {"vx_": 0.005, "vy_": 0.0005, "yaw_rate_": 1e-4, "yaw_max": math.degrees(1e-4),
            "sideslip_": math.degrees(5e-5), "fx_max": 2.5, "fy_max": 2.5, "fz_": 0.25,
            "torque_": 1.0}  # fmt: skip
TIMING = ("ecu_cycle_median_us", "ecu_cycle_p99_us", "valid_fraction")


def _cli_json(argv: list[str]) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0, argv
    return json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """``fleet/*.log``: three traffic.log of ``vecu run --duration 1``, with their summaries."""
    root = tmp_path_factory.mktemp("fleet")
    (root / "fleet").mkdir()
    runs = {}
    for scen, seed, mode in RUNS:
        out = root / f"run-{scen}"
        doc = _cli_json(["run", "--scenario", scen, "--model", "twotrack", "--seed", str(seed),
                         "--mode", mode, "--duration", "1", "--no-report", "--no-progress",
                         "--out", str(out), "--json"])  # fmt: skip
        log = root / "fleet" / f"{scen}.log"
        shutil.copyfile(out / "traffic.log", log)
        runs[str(log)] = (doc, mode)
    return root, runs


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)


def _tolerance(key: str, value: float) -> float:
    if "_rel_" in key:  # relative figures: the quantisation is small against the pooled truth
        return 0.02 * abs(value) + 1e-3
    for prefix, tol in HALF_LSB.items():
        if key.startswith(prefix):
            return tol * (1 + 1e-9)
    raise AssertionError(f"no truth resolution known for the metric {key}")


def test_fleet_of_own_logs_scored_as_vecu_replay_alone(client, fleet, tmp_path):
    root, runs = fleet
    (root / "fleet" / "broken.log").write_text("(1.0) can0 0A0#00\nnot a candump line\n")
    spec = load_spec(write_spec(root / "f.toml", '[fleet]\nlogs = "fleet/*.log"\n'))
    assert len(spec.cells) == 4
    store_dir = tmp_path / "c"
    store_dir.mkdir()
    out = execute(client, spec.cells, ResultStore(store_dir))
    assert (out.ran, out.errors, out.failed) == (4, 1, [])  # the broken log stops nothing
    rows = read_rows(store_dir / "results.parquet")
    assert sorted(r["run_id"] for r in rows) == sorted(c.run_id for c in spec.cells)
    by_log = {r["log"]: r for r in rows}
    broken = by_log.pop(str(root / "fleet" / "broken.log"))
    assert "is broken" in broken["error"] and broken["rerun"].startswith("vecu replay ")
    assert set(by_log) == set(runs)
    for log, row in by_log.items():
        assert row["error"] == "" and row["cpu_s"] > 0  # the worker's CPU time over the run
        alone = _cli_json(["replay", log, "--out", str(tmp_path / Path(log).stem), "--json"])
        run_doc, mode = runs[log]
        assert row["mode"] == alone["mode"] == mode  # the mode the log was recorded in
        assert alone["metrics"], log
        for k, v in alone["metrics"].items():
            assert _same(row[k], math.nan if v is None else v), (log, k, row[k], v)
        for k in ("valid_fraction", "cycles", "duration_s"):
            assert row[k] == alone[k], k
        for k, v in alone["counters"].items():
            if isinstance(v, int | float) and not isinstance(v, bool):
                assert row[f"c_{k}"] == v, k
        # and the figures are the run's own, to the resolution of the logged truth
        ran = {k: v for k, v in run_doc["metrics"].items() if k not in TIMING}
        assert set(ran) == set(alone["metrics"]), log
        for k, v in ran.items():
            got = alone["metrics"][k]
            assert abs(got - v) <= _tolerance(k, v), (log, k, got, v)
    # resumed: the finished logs are skipped, a log added to the folder is the only run
    again = execute(client, spec.cells, ResultStore(store_dir))
    assert (again.skipped, again.ran) == (4, 0)
    shutil.copyfile(next(iter(runs)), root / "fleet" / "zz-added.log")
    spec2 = load_spec(root / "f.toml")
    more = execute(client, spec2.cells, ResultStore(store_dir))
    assert (more.total, more.skipped, more.ran, more.errors) == (5, 4, 1, 0)
    rows2 = read_rows(store_dir / "results.parquet")
    assert len(rows2) == 5 and len({r["run_id"] for r in rows2}) == 5
    old = {r["run_id"]: r for r in rows}
    for r in rows2:  # the first four rows were kept as they were, not run again
        if (o := old.get(r["run_id"])) is not None:
            assert (r["wall_s"], r["worker"]) == (o["wall_s"], o["worker"])


def test_fleet_row_of_a_real_cars_log(client, tmp_path):
    """The Subaru log with its DBC and mapping: valid fraction and counters, metrics null."""
    (tmp_path / "logs").mkdir()
    log = tmp_path / "logs" / "can_sample.log"
    with gzip.open(SUBARU / "can_sample.log.gz", "rb") as src, log.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    dbc = str(SUBARU / "sample_can_spec.dbc")
    body = f'[fleet]\nlogs = "logs"\ndbc = "{dbc}"\nmapping = "subaru_motec"\n'
    spec = load_spec(write_spec(tmp_path / "s.toml", body))
    assert len(spec.cells) == 1
    out = execute(client, spec.cells, ResultStore(tmp_path))
    assert (out.ran, out.errors, out.failed) == (1, 0, [])
    (row,) = read_rows(tmp_path / "results.parquet")
    alone = _cli_json(["replay", str(log), "--dbc", dbc, "--mapping", "subaru_motec",
                       "--out", str(tmp_path / "r"), "--json"])  # fmt: skip
    assert alone["metrics"] is None  # no truth in another car's log
    assert row["error"] == "" and row["mode"] == alone["mode"]
    assert row["cycles"] == alone["cycles"] == 9029 and row["valid_fraction"] > 0.99
    assert row["valid_fraction"] == alone["valid_fraction"]
    assert row["c_frames_taken"] == alone["counters"]["frames_taken"] > 18000
    assert row["c_nonfinite"] == 0
    for k in ("vx_max_abs_err", "torque_rms_err", "fz_max_abs_err_daN"):
        assert row.get(k) is None, k
