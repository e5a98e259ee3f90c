"""tools.bench.false_alarms: the false-alarm figures of a campaign's rows (fault-free runs)."""

from __future__ import annotations

import json

import pytest

from vecu.tools.bench.false_alarms import STARTUP_CYCLES, main, markdown, summarise


def _row(mode: str, **counters) -> dict:
    row = {"run_id": f"r{len(counters)}", "mode": mode, "error": None, "rerun": "vecu run ...",
           "c_cycles": 1000, "c_quality_cycles_invalid": STARTUP_CYCLES,
           "c_quality_cycles_degraded": 0, "c_scale_unsure": 0}  # fmt: skip
    return row | counters


def test_flags_and_invalid_cycles_beyond_the_start_up_are_counted_per_mode():
    rows = [
        _row("ekf"),
        _row("ekf", c_xflag_cycles_gyro=30, c_inconsistent_cycles_RR=10),
        _row("ekf", c_quality_cycles_invalid=STARTUP_CYCLES + 20, c_scale_unsure=1),
        _row("paper", c_offset_cycles_ax=5, c_quality_cycles_degraded=100),
        _row("paper", error="could not run"),
    ]
    s = summarise(rows)
    assert s["ekf"]["runs"] == 3 and s["ekf"]["cycles"] == 3000
    assert s["ekf"]["flag_cycles"] == {"c_inconsistent_cycles_RR": 10, "c_xflag_cycles_gyro": 30}
    assert s["ekf"]["flag_share"] == pytest.approx(40 / 3000)
    assert len(s["ekf"]["runs_flagged"]) == 1 and s["ekf"]["unsure_runs"] == 1
    assert s["ekf"]["invalid_share"] == pytest.approx(20 / 3000)  # the start-up is not counted
    assert s["paper"]["runs"] == 1 and s["paper"]["errors"] == 1
    assert s["paper"]["flag_share"] == pytest.approx(5 / 1000)
    assert s["paper"]["degraded_share"] == pytest.approx(0.1)
    assert "| ekf | 3 | 3000 | 40 |" in markdown(s, "x")


def test_the_command_refuses_a_folder_without_results_and_an_existing_output(tmp_path, capsys):
    assert main([str(tmp_path), str(tmp_path / "out.json")]) == 2
    assert "no results.parquet" in capsys.readouterr().err
    pytest.importorskip("pyarrow")
    from vecu.tools.campaign.store import ResultStore  # noqa: F401  (the campaign extra is there)

    mine = tmp_path / "mine.json"
    mine.write_text("{}")
    (tmp_path / "results.parquet").write_bytes(b"")
    assert main([str(tmp_path), str(mine)]) == 2
    assert "exists" in capsys.readouterr().err and json.loads(mine.read_text()) == {}
