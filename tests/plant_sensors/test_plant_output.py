"""The whole plant's output is what it was before the plant was made fast (issue 25).

Every case of ``plant_output`` (the paper's braking in turn on vehicle 2 with realistic
sensors, the sine with dwell on vehicle 1 with offsets, the two-track model with sensor faults,
ideal sensors on vehicle 3, the CommonRoad package's model) is run whole and its frames (ID,
time, bytes) and truth compared, digest by digest per half second, with the fixture the former
plant wrote; the truth at every plant step of every shipped scenario on both compiled models,
and a run that ends in the multi-body model's range error, likewise.
"""

from __future__ import annotations

import json

import pytest

from tests.plant_sensors.plant_output import (
    BLOCK_NS,
    CASES,
    FIXTURE,
    STOP_CASES,
    TRUTH_CASES,
    record,
    record_stop,
    record_truth,
)

WANT = json.loads(FIXTURE.read_text(encoding="utf-8"))


def _same(got: dict, want: dict) -> None:
    for key, w in want.items():
        g = got[key]
        if isinstance(w, list):
            bad = [i for i, (a, b) in enumerate(zip(g, w, strict=True)) if a != b]
            assert not bad, f"{key}: first differs at {bad[0] * BLOCK_NS * 1e-9:.1f} s"
        else:
            assert g == w, key


def test_the_fixture_holds_the_required_cases():
    assert {"paper_v2_realistic", "sine_v1_offsets"} <= set(WANT["cases"]) == set(CASES)
    assert set(WANT["truth_cases"]) == set(TRUTH_CASES) and set(WANT["stop_cases"]) == {*STOP_CASES}


@pytest.mark.parametrize("name", sorted(CASES))
def test_frames_and_truth_are_the_former_plants(name):
    _same(record(name), WANT["cases"][name])


@pytest.mark.parametrize("name", sorted(TRUTH_CASES))
def test_truth_at_every_step_is_the_former_plants(name):
    _same(record_truth(name), WANT["truth_cases"][name])


@pytest.mark.parametrize("model", STOP_CASES)
def test_a_run_into_the_models_range_ends_as_before(model):
    got = record_stop(model)
    _same(got, WANT["stop_cases"][model])
    assert "standstill" in got["error"]
