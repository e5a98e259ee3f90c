"""The README's accuracy table is the bench's, never typed: it equals what the committed bench
result renders (docs/accuracy.json, written by ``python -m vecu.tools.bench.accuracy``)."""

from __future__ import annotations

import json
from pathlib import Path

from vecu.tools.bench.accuracy import BEGIN, END, render_readme
from vecu.tools.identify.sets import TEST, TRAINING

ROOT = Path(__file__).resolve().parents[2]


def test_readme_block_is_the_bench_output():
    result = json.loads((ROOT / "docs" / "accuracy.json").read_text())
    readme = (ROOT / "README.md").read_text()
    block = BEGIN + readme.split(BEGIN, 1)[1].split(END, 1)[0] + END
    assert block == render_readme(result)


def test_the_committed_result_uses_the_declared_sets():
    result = json.loads((ROOT / "docs" / "accuracy.json").read_text())
    assert result["sets"] == {"training": list(TRAINING), "test": list(TEST)}
    assert {c["scenario"] for c in result["cells"] if c["set"] == "test"} == set(TEST)
