"""Accuracy bench: scenarios x CommonRoad vehicles x sensor presets x observer modes, MB plant.

The evaluation that cannot be tuned to by accident: the scenarios are split into a declared
training set (what ``vecu identify`` and any tuning may see) and a test set (never tuned or
identified on), reported separately (``TRAINING``, ``TEST``). Each cell is one multi-body plant
run (lockstep, seed 0 unless told) seen by one ECU per mode on the same frames
(``tools.bench.multimode``), scored with ``tools.rig.metrics.paper_metrics`` over the valid cycles
(the same figures ``vecu run`` prints). Not a test: figures, no pass/fail.

Sensor presets: ``realistic``, ``ideal``, ``offsets`` (``plant.sensors.config``) and
``shifted``: realistic, with the IMU's frame 2 ms (+-0.5, uniform) and the steering's 7 ms
(+-0.5, Gaussian) after the wheel speeds (``plant.broadcast_schedule``), as on a real bus
where each sender has its own phase; in the training and the test set alike. A ``shifted``
cell runs the plant once per mode (``EmbeddedRun``; ``multimode``'s shadow ECUs would be
scored on the truth at the main ECU's deadline, which the phases move after t).

    python -m vecu.tools.bench.accuracy OUT.json [--vehicles 1,2,3]
        [--sensors realistic,ideal,offsets,shifted] [--modes paper,extended,ekf]
        [--scenarios a,b] [--seeds 0] [--md OUT.md]
        [--readme README.md]

Writes OUT.json ({"cells": [...], "sets": ..., "figures": ...}), a Markdown report (OUT.md,
default: the JSON path with .md) and, with ``--readme``, the summary table between the
README's ``<!-- accuracy:begin -->`` and ``<!-- accuracy:end -->`` markers (so the README's
accuracy table is produced here, never typed). ``render_readme`` rebuilds that table from a
JSON; a test checks the README against the committed JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
from pathlib import Path

from vecu.ecu.observer import MODE_NAMES
from vecu.plant.broadcast_schedule import Schedule, SendTiming
from vecu.plant.sensors.config import PRESETS, SensorConfig
from vecu.tools.bench.multimode import run_modes, scenario_for
from vecu.tools.identify.sets import TEST, TRAINING, VEHICLES
from vecu.tools.rig.embedded import EmbeddedRun, observer_params_for
from vecu.tools.rig.metrics import GOALS, PAPER_FIGURES, STUDY_FIGURES

log = logging.getLogger(__name__)

# The declared sets, one declaration for identification and this bench (tools.identify.sets)
MODES = ("paper", "extended", "ekf")
SENSORS = ("realistic", "ideal", "offsets", "shifted")
# [ms] the senders' phases of the ``shifted`` preset (module docstring)
SHIFTED = Schedule(imu=SendTiming(2.0, 0.5, "uniform"), sas=SendTiming(7.0, 0.5, "gaussian"))
# (metric key, column title, format)
COLUMNS = (
    ("vx_max_abs_err", "eVx m/s", "{:.3f}"),
    ("vy_max_abs_err", "eVy m/s", "{:.3f}"),
    ("yaw_max_abs_err_deg", "yaw deg", "{:.2f}"),
    ("fx_rel_rms_err", "Fx rel RMS", "{:.3f}"),
    ("fy_rel_rms_err", "Fy rel RMS", "{:.3f}"),
    ("fz_max_abs_err_daN", "Fz daN", "{:.1f}"),
    ("torque_rms_err", "T RMS Nm", "{:.1f}"),
)
BEGIN, END = "<!-- accuracy:begin -->", "<!-- accuracy:end -->"


def set_of(scenario: str) -> str:
    return "training" if scenario in TRAINING else ("test" if scenario in TEST else "other")


def run(
    out_path: str | Path | None = None,
    scenarios: tuple[str, ...] = TRAINING + TEST,
    vehicles: tuple[int, ...] = VEHICLES,
    sensors: tuple[str, ...] = SENSORS,
    modes: tuple[str, ...] = MODES,
    seeds: tuple[int, ...] = (0,),
    md_path: str | Path | None = None,
    readme: str | Path | None = None,
) -> dict:
    """The whole matrix; writes JSON, Markdown (and the README block) when paths are given."""
    cells = []
    for vehicle in vehicles:
        for name in scenarios:
            for preset in sensors:
                for seed in seeds:
                    t0 = time.perf_counter()
                    try:
                        res = _run_cell(name, vehicle, preset, seed, modes)
                    except Exception as exc:  # a scenario the model cannot run: recorded
                        log.warning("%s v%d %s: %s", name, vehicle, preset, exc)
                        res = {m: {"metrics": {}, "counters": {}, "error": str(exc)} for m in modes}
                    wall = time.perf_counter() - t0
                    log.info("%s v%d %s seed %d: %.1f s", name, vehicle, preset, seed, wall)
                    for mode, r in res.items():
                        cells.append(
                            {
                                "scenario": name,
                                "set": set_of(name),
                                "vehicle": vehicle,
                                "sensors": preset,
                                "mode": mode,
                                "seed": seed,
                                "wall_s": wall,
                                "metrics": r["metrics"],
                                "quality": {
                                    q: r["counters"].get(f"quality_cycles_{q}", 0)
                                    for q in ("valid", "degraded", "invalid")
                                },
                                "error": r.get("error"),
                            }
                        )
    result = {
        "model": "mb",
        "sets": {"training": list(TRAINING), "test": list(TEST)},
        "figures": {"paper": PAPER_FIGURES, "study": STUDY_FIGURES, "goal": GOALS},
        "cells": cells,
    }
    if out_path is not None:
        out = Path(out_path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(_finite(result), indent=1, sort_keys=True) + "\n")
        md = Path(md_path) if md_path else out.with_suffix(".md")
        md.write_text(markdown(result), encoding="utf-8")
    if readme is not None:
        update_readme(readme, result)
    return result


def sensor_config(preset: str) -> SensorConfig:
    """The sensor set of a preset name (``SENSORS``)."""
    if preset == "shifted":
        return dataclasses.replace(SensorConfig.realistic(), schedule=SHIFTED)
    return PRESETS[preset]()


def _run_cell(name: str, vehicle: int, preset: str, seed: int, modes: tuple[str, ...]) -> dict:
    cfg = sensor_config(preset)
    if cfg.schedule.is_default:
        return run_modes(name, vehicle, cfg, seed, modes)
    out = {}
    for mode in modes:  # one plant run per mode (module docstring)
        sc = scenario_for(name, vehicle)
        run = EmbeddedRun(sc, seed=seed, sensors=cfg, params=observer_params_for(sc.vehicle),
                          mode=MODE_NAMES.index(mode), truth=False, bus="lockstep")  # fmt: skip
        res = run.run()
        out[mode] = {"metrics": res.metrics, "counters": res.counters}
    return out


def _finite(obj):
    """NaN and inf as null: the JSON stays standard."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


def worst(cells: list[dict], key: str) -> float | None:
    vals = [c["metrics"].get(key) for c in cells]
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    return max(vals) if vals else None


def _fmt(v: float | None, fmt: str, bar: float | None) -> str:
    if v is None:
        return "-"
    text = fmt.format(v)
    return text if bar is None or v <= bar else f"**{text}**"


def summary_table(result: dict, sensors: str = "realistic") -> str:
    """Worst case over the test-set scenarios, per vehicle and mode (bold: above the study bar)."""
    cells = [c for c in result["cells"] if c["set"] == "test" and c["sensors"] == sensors]
    study = result["figures"]["study"]
    head = ["vehicle", "mode"] + [c[1] for c in COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    vehicles = sorted({c["vehicle"] for c in cells})
    modes = [m for m in MODES if any(c["mode"] == m for c in cells)]
    for v in vehicles:
        for m in modes:
            sel = [c for c in cells if c["vehicle"] == v and c["mode"] == m]
            row = [str(v), m] + [_fmt(worst(sel, k), f, study.get(k)) for k, _t, f in COLUMNS]
            lines.append("| " + " | ".join(row) + " |")
    bars = [
        ("paper's figures (Callas)", result["figures"]["paper"]),
        ("study bar (issue 13)", study),
        ("goal (SPEC 5)", result["figures"]["goal"]),
    ]
    for label, fig in bars:
        row = ["", label] + [f"{fig[k]:g}" if k in fig else "-" for k, _t, _f in COLUMNS]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def offsets_growth(result: dict, mode: str = "ekf") -> dict[str, float]:
    """Worst ratio (offsets preset / realistic) per metric over the test cells of ``mode``."""
    out: dict[str, float] = {}
    by = {}
    for c in result["cells"]:
        if c["set"] == "test" and c["mode"] == mode and c["sensors"] in ("realistic", "offsets"):
            by[(c["scenario"], c["vehicle"], c["seed"], c["sensors"])] = c["metrics"]
    for (s, v, seed, preset), m in by.items():
        if preset != "offsets" or (s, v, seed, "realistic") not in by:
            continue
        ref = by[(s, v, seed, "realistic")]
        for k, _t, _f in COLUMNS:
            if k in m and k in ref and ref[k]:
                out[k] = max(out.get(k, 0.0), m[k] / ref[k])
    return out


def markdown(result: dict) -> str:
    parts = [
        "# Accuracy on the multi-body plant",
        "",
        "Generated by `python -m vecu.tools.bench.accuracy`; do not edit by hand.",
        f"Training set (identification and tuning): {', '.join(result['sets']['training'])}. "
        f"Test set (never tuned on): {', '.join(result['sets']['test'])}.",
        "",
    ]
    for preset in sorted({c["sensors"] for c in result["cells"]}):
        parts += [f"## Test set, worst case, {preset} sensors", "", summary_table(result, preset)]
        parts.append("")
    growth = offsets_growth(result)
    if growth:
        parts += ["## ekf mode: offsets preset against realistic (worst ratio, test set)", ""]
        parts.append(", ".join(f"{k} x{v:.2f}" for k, v in growth.items()))
        parts.append("")
    parts += ["## Every cell", ""]
    head = ["set", "scenario", "vehicle", "sensors", "mode"] + [c[1] for c in COLUMNS] + ["VALID"]
    parts += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in result["cells"]:
        m = c["metrics"]
        q = c.get("quality", {})
        n = sum(q.values()) or 1
        row = [c["set"], c["scenario"], str(c["vehicle"]), c["sensors"], c["mode"]]
        row += [_fmt(m.get(k), f, None) for k, _t, f in COLUMNS]
        row.append(f"{100 * q.get('valid', 0) / n:.0f} %" if q else "-")
        parts.append("| " + " | ".join(row) + " |")
    return "\n".join(parts) + "\n"


def render_readme(result: dict) -> str:
    """The README's accuracy block (between the markers) for ``result``."""
    return "\n".join(
        [
            BEGIN,
            "Worst case over the test-set scenarios "
            f"({', '.join(result['sets']['test'])}), realistic sensors, multi-body plant; "
            "bold: above the study bar. Produced by `python -m vecu.tools.bench.accuracy` "
            "(full tables: docs/ACCURACY.md).",
            "",
            summary_table(result, "realistic"),
            END,
        ]
    )


def update_readme(path: str | Path, result: dict) -> None:
    p = Path(path)
    text = p.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise ValueError(f"{p} has no {BEGIN} ... {END} block to fill")
    head, rest = text.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    p.write_text(head + render_readme(result) + tail, encoding="utf-8")


def _csv(text: str, cast=str) -> tuple:
    return tuple(cast(s) for s in text.split(",") if s)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vecu.tools.bench.accuracy", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("out", help="JSON output path")
    ap.add_argument("--scenarios", default=",".join(TRAINING + TEST))
    ap.add_argument("--vehicles", default=",".join(map(str, VEHICLES)))
    ap.add_argument("--sensors", default=",".join(SENSORS))
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--md", default=None, help="Markdown output (default: OUT with .md)")
    ap.add_argument("--readme", default=None, help="README whose accuracy block to update")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    res = run(
        args.out,
        _csv(args.scenarios),
        _csv(args.vehicles, int),
        _csv(args.sensors),
        _csv(args.modes),
        _csv(args.seeds, int),
        args.md,
        args.readme,
    )
    sys.stdout.write(summary_table(res) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
