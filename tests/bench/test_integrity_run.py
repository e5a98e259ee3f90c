"""One tiny real integrity run through the bench's process pool (one worker): one fault, one
scenario cut to 3 s, the ekf mode, and its fault-free reference; every row has every key and
the JSON and Markdown outputs are written."""

from __future__ import annotations

import json

import pytest

from vecu.tools.bench import integrity as ib
from vecu.tools.bench import integrity_tables as it
from vecu.tools.bench import integrity_verdict as iv

COMMON = {"fault", "scenario", "vehicle", "mode", "seed", "kinds", "cycles", "sim_s", "valid",
          "false_alarm_share", "not_valid_share", "error", "wall_s"}  # fmt: skip
FAULTY = COMMON | {"onset_s", "expected", "detect_s", "blamed", "blamed_other", "blame_right",
                   "availability", "ref_valid", "ratio", "verdict", "misses"}  # fmt: skip


@pytest.mark.slow
def test_one_fault_one_scenario_gives_complete_rows(tmp_path):
    out = tmp_path / "integrity.json"
    lines: list[str] = []
    res = ib.run(out, faults=("gyro_stuck",), scenarios=("paper_braking_in_turn",),
                 vehicles=(2,), modes=("ekf",), duration=3.0, workers=1,
                 progress=lines.append)  # fmt: skip
    rows = {r["fault"]: r for r in res["rows"]}
    assert set(rows) == {"none", "gyro_stuck"} and len(lines) == 2
    assert set(rows["none"]) == COMMON and set(rows["gyro_stuck"]) == FAULTY
    row = rows["gyro_stuck"]
    assert row["error"] is None and row["cycles"] == 300
    assert set(row["ratio"]) == set(row["verdict"]) == {k for k, _ in iv.FIGURES}
    assert set(row["verdict"].values()) <= {"OK", "MISS", "-"}
    assert row["ref_valid"] == rows["none"]["valid"]
    assert res["settings"]["commit"] and res["settings"]["duration"] == 3.0
    doc = json.loads(out.read_text())
    assert doc["rows"][1]["fault"] == "gyro_stuck"
    assert "| gyro_stuck | ekf | " in out.with_suffix(".md").read_text()


@pytest.mark.slow
def test_each_seed_is_scored_against_its_own_fault_free_run(tmp_path):
    """Two sensor seeds: two references and two faulty rows; each faulty row's reference is
    the fault-free run of its own seed (the noise differs, so the references differ)."""
    res = ib.run(None, faults=("gyro_stuck",), scenarios=("paper_braking_in_turn",),
                 vehicles=(2,), modes=("ekf",), seeds=(0, 1), duration=2.5,
                 workers=1)  # fmt: skip
    rows = {(r["fault"], r["seed"]): r for r in res["rows"]}
    assert set(rows) == {("none", 0), ("none", 1), ("gyro_stuck", 0), ("gyro_stuck", 1)}
    assert rows[("none", 0)]["valid"] != rows[("none", 1)]["valid"]
    for seed in (0, 1):
        assert rows[("gyro_stuck", seed)]["ref_valid"] == rows[("none", seed)]["valid"]
    assert res["settings"]["seeds"] == [0, 1]
    assert "seeds 0, 1" in it.markdown(res)
