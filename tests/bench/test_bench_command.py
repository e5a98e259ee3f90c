"""``vecu bench --quick``: one run writes every figure, finite; ``--compare`` prints ratios.

Checks the shape of the results, never their size (benchmarks are not tests).
"""

from __future__ import annotations

import json
import math

import pytest

from vecu.tools.bench import suite
from vecu.tools.cli import main

EXPECTED = [
    "codec.decode.cantools",
    "codec.decode.single",
    "codec.decode.batch",
    "codec.encode.cantools",
    "codec.encode.single",
    "codec.encode.batch",
    "observer.step.compiled",
    "observer.step.pure_python",
    "observer.step.numpy",
    "ecu.cycle",
    "latency.in_process.e2e",
    "latency.in_process.processing",
    "realtime_1ms.normal.jitter",
    "realtime_1ms.normal.miss_rate",
    "alloc.net_blocks_per_cycle",
    "alloc.calls_per_cycle.ours",
    "plant.mb.speed",
    "plant.twotrack.speed",
]
CROSS = ["raw_response", "phase_wait", "processing", "delivery", "e2e"]


def _finite(v) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


@pytest.mark.slow
def test_bench_quick_writes_every_figure_finite(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    figs = res["figures"]
    for name in EXPECTED:
        assert name in figs, name
    cross = res["details"]["latency"]["udp_multicast"]
    if "skipped" not in cross:  # needs a network namespace; the reason is in the JSON
        for k in CROSS:
            assert f"latency.udp_multicast.{k}" in figs
    for name, f in figs.items():
        if "value" in f:
            assert _finite(f["value"]), name
        else:
            assert _finite(f["median"]) and _finite(f["p99"]), name
            assert _finite(f["max"]) or f.get("note"), name
    table = capsys.readouterr().out
    assert "codec.decode.cantools" in table and "plant.twotrack.speed" in table
    # compare against itself: every ratio 1.00
    assert main(["bench", "--quick", "--only", "plant", "--compare", str(out)]) == 0
    text = capsys.readouterr().out
    assert "new/old" in text and "plant.twotrack.speed" in text


def test_compare_gives_new_over_old():
    old = {
        "figures": {
            "a": {"median": 2.0, "p99": 4.0, "max": 8.0},
            "b": {"value": 10.0},
            "gone": {"value": 1.0},
        }
    }
    new = {"figures": {"a": {"median": 1.0, "p99": 4.0, "max": 16.0}, "b": {"value": 5.0}}}
    text = suite.compare(old, new)
    line_a = next(ln for ln in text.splitlines() if ln.startswith("a "))
    assert line_a.split()[-3:] == ["0.50", "1.00", "2.00"]
    assert "0.50" in next(ln for ln in text.splitlines() if ln.startswith("b "))
    assert "only in the old run: gone" in text


def test_bench_usage_errors_exit_2(tmp_path, capsys):
    assert main(["bench", "--only", "nope"]) == 2
    bad = tmp_path / "x.json"
    bad.write_text("{}")
    assert main(["bench", "--compare", str(bad)]) == 2
    assert "no figures" in capsys.readouterr().err
