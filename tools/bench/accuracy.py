"""Accuracy matrix: every scenario x {ideal, realistic} sensors x {paper, extended} observer.

Each cell is one ``tools.embedded.EmbeddedRun`` on the CommonRoad multi-body plant (``mb``),
lockstep, seed 0 unless told otherwise, scored with ``tools.metrics.paper_metrics`` over the
valid cycles (the same metrics ``vecu run`` prints). The paper's targets (``PAPER_TARGETS``) are
for its braking in turn only; the other scenarios are reported against the same figures to show
how far the tuning carries. Not a test: figures, no pass/fail.

    python -m tools.bench.accuracy OUT.json [--scenarios a,b] [--seeds 0,1] [--md OUT.md]

Writes OUT.json ({"cells": [...], "targets": {...}}) and a Markdown table (OUT.md, default: the
JSON path with the suffix .md).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

from ecu.observer import MODE_EXTENDED, MODE_PAPER
from plant import scenarios
from tools.embedded import EmbeddedRun
from tools.metrics import PAPER_TARGETS

log = logging.getLogger(__name__)

MODES = {"paper": MODE_PAPER, "extended": MODE_EXTENDED}
SENSORS = ("ideal", "realistic")
# (metric key, column title, format)
COLUMNS = (
    ("vx_max_abs_err", "eVx m/s", "{:.3f}"),
    ("vy_max_abs_err", "eVy m/s", "{:.3f}"),
    ("yaw_max_abs_err_deg", "yaw deg", "{:.2f}"),
    ("fx_rel_err", "Fx rel", "{:.2f}"),
    ("fx_rel_rms_err", "Fx rel RMS", "{:.3f}"),
    ("fy_rel_err", "Fy rel", "{:.2f}"),
    ("fy_rel_rms_err", "Fy rel RMS", "{:.3f}"),
    ("fz_max_abs_err_daN", "Fz daN", "{:.1f}"),
    ("torque_rms_err", "T RMS Nm", "{:.1f}"),
    ("valid_fraction", "valid", "{:.2f}"),
)


def run_cell(scenario: str, sensors: str, mode: str, seed: int = 0) -> dict:
    """One run; returns its description and metrics."""
    t0 = time.perf_counter()
    res = EmbeddedRun(scenario, model="mb", seed=seed, sensors=sensors, mode=MODES[mode]).run()
    return {
        "scenario": scenario,
        "sensors": sensors,
        "mode": mode,
        "seed": seed,
        "wall_s": time.perf_counter() - t0,
        "metrics": res.metrics,
    }


def run(
    out_path: str | Path | None = None,
    scenario_names: list[str] | None = None,
    seeds: tuple[int, ...] = (0,),
    md_path: str | Path | None = None,
) -> dict:
    """The whole matrix; writes JSON (and Markdown) when ``out_path`` is given."""
    names = scenario_names or scenarios.names()
    cells = []
    for name in names:
        for sensors in SENSORS:
            for mode in MODES:
                for seed in seeds:
                    cell = run_cell(name, sensors, mode, seed)
                    log.info("%s %s %s seed %d: %.1f s", name, sensors, mode, seed, cell["wall_s"])
                    cells.append(cell)
    result = {"model": "mb", "targets": dict(PAPER_TARGETS), "cells": cells}
    if out_path is not None:
        out = Path(out_path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2, sort_keys=True), encoding="utf-8")
        md = Path(md_path) if md_path else out.with_suffix(".md")
        md.write_text(markdown(result), encoding="utf-8")
    return result


def markdown(result: dict) -> str:
    """The matrix as a Markdown table; a metric above its paper target is marked with *."""
    targets = result["targets"]
    head = ["scenario", "sensors", "mode", "seed"] + [c[1] for c in COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in result["cells"]:
        m = c["metrics"]
        row = [c["scenario"], c["sensors"], c["mode"], str(c["seed"])]
        for key, _title, fmt in COLUMNS:
            if key not in m:
                row.append("-")
                continue
            text = fmt.format(m[key])
            if key in targets and m[key] > targets[key]:
                text += "*"
            row.append(text)
        lines.append("| " + " | ".join(row) + " |")
    tgt = ", ".join(f"{k} {v:g}" for k, v in targets.items())
    lines.append("")
    lines.append(f"`*` above the paper's target ({tgt}); targets are for the braking in turn.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.bench.accuracy", description=__doc__)
    ap.add_argument("out", help="JSON output path")
    ap.add_argument("--scenarios", default="", help="comma-separated subset (default: all)")
    ap.add_argument("--seeds", default="0", help="comma-separated seeds (default: 0)")
    ap.add_argument("--md", default=None, help="Markdown output (default: OUT with .md)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    names = [s for s in args.scenarios.split(",") if s] or None
    seeds = tuple(int(s) for s in args.seeds.split(",") if s)
    res = run(args.out, names, seeds, args.md)
    sys.stdout.write(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
