"""A run without a valid estimate, or with figures that cannot be computed, exits 1 and says
why in one line; its summary.json is standard JSON either way."""

from __future__ import annotations

import json
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import one_sentence

from vecu.tools.cli.verdict import run_verdict, why_no_valid

RUN = ["run", "--model", "twotrack", "--no-report", "--no-progress"]


def _strict(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))


def test_a_one_second_run_scores_what_it_can_in_standard_json(vecu, tmp_path):
    """1 s of straight driving has no force above the 300 N floor: no relative figure (SPEC
    5: the max error in N instead), nothing non-finite, exit 0 (it was Infinity and exit 1)."""
    rc, _out, err = vecu([*RUN, "--duration", "1", "--out", str(tmp_path)])
    assert rc == 0, err
    doc = _strict((tmp_path / "summary.json").read_text())
    m = doc["metrics"]
    assert "fy_rel_rms_err" not in m and "fy_peak_rel_err" not in m
    assert m["fy_max_abs_err_N"] is not None and m["vx_max_abs_err"] is not None


def test_json_on_stdout_is_standard_too(vecu, tmp_path):
    rc, out, _ = vecu([*RUN, "--duration", "1", "--json", "--out", str(tmp_path)])
    assert rc == 0 and _strict(out)["metrics"]["fx_max_abs_err_N"] is not None


def test_inputs_all_dropped_exit_1_with_the_cause(vecu, tmp_path):
    faults = "drop=1:ids=0xA0/0xA1/0xB0/0xC0"  # every input, the truth frames still pass
    rc, out, err = vecu([*RUN, "--duration", "1", "--faults", faults, "--out", str(tmp_path)])
    assert rc == 1
    one_sentence(err, "no estimate was valid in 101 cycles", "none of the", "usable input")
    assert "valid 0.0 %" in out
    assert _strict((tmp_path / "summary.json").read_text())["metrics"]["valid_fraction"] == 0


@pytest.mark.parametrize(
    ("counters", "needle"),
    [
        ({"frames_rx": 0, "frames_taken": 0}, "no frame reached the ECU"),
        ({"frames_rx": 10, "frames_taken": 0, "unknown_id": 10, "fd_frames": 10}, "CAN FD"),
        ({"frames_rx": 9, "frames_taken": 9, "plausibility_IMU": 9}, "plausibility failures 9"),
    ],
)
def test_why_no_valid_names_the_cause(counters, needle):
    assert needle in why_no_valid(counters)


def test_a_scored_run_is_0():
    assert run_verdict({"valid_fraction": 0.5, "vx_max_abs_err": 0.01}, {"cycles": 10}) == (0, None)
    status, reason = run_verdict({"valid_fraction": 0.5, "fx_rel_rms_err": float("nan")}, {})
    assert status == 1 and "fx_rel_rms_err" in reason
