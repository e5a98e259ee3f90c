"""Drive-calibrated against truth-calibrated: what a real car's ekf gives up (issue 22).

For each CommonRoad vehicle: its calibration drives (``DRIVES``: the `calibration_drive`
scenario and one firm straight braking) are run on the multi-body plant (realistic sensors,
seed 0) and logged; a data sheet is written as a user would have it from the car's
papers and a weighbridge (``sheet_for``: mass and axle loads ``MASS_ERROR`` off, the CG height
``CG_ERROR`` off, the rest as the papers state it); ``vecu identify --drive`` calibrates the
car from that log alone (its truth frames are never read). Then each test scenario
(``tools.identify.sets.TEST``, never identified or tuned on) is run once per column:
    ekf drive      the ekf mode on the drive-calibrated file
    ekf truth      the ekf mode on the shipped, truth-identified file (cr_vehicleN)
    paper          the paper's observer on the shipped file
and scored with the SPEC 5 metrics over the cycles sent valid (``tools.bench.multimode``).

    python -m vecu.tools.bench.drive_calibration OUT.json [--vehicles 1,2] [--scenarios a,b]
        [--md OUT.md]

Writes OUT.json ({"cells": [...], "worst": ...}) and a Markdown table (OUT.md, default: the
JSON path with .md): per vehicle and column the worst figure over the scenarios, and the ratio
drive / truth. Not a test: figures, no pass/fail.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

from vecu.tools.bench.accuracy import COLUMNS
from vecu.tools.bench.multimode import run_modes
from vecu.tools.identify.sets import TEST
from vecu.tools.rig.embedded import EmbeddedRun, observer_params_for

MASS_ERROR = 0.02  # [-] the weighbridge's mass and axle loads this much high (within 3 %)
CG_ERROR = 0.10  # [-] the CG height estimate this much high
STEERING_RATIO = 16.0  # [-] the plant's steering column (the papers' figure)
COLUMN_NAMES = ("ekf drive", "ekf truth", "paper")
# the recommended calibration drive: the manoeuvres of `calibration_drive` and one firm straight
# braking (hard_braking_stop, 0.85 g: the longitudinal tire curve); both in the training set
DRIVES = ("calibration_drive", "hard_braking_stop")


def sheet_for(vehicle: int, mass_error: float = MASS_ERROR, cg_error: float = CG_ERROR) -> str:
    """The data sheet of CommonRoad vehicle ``vehicle`` as a user would fill it: the whole
    car's mass and its axle loads as a weighbridge reads them, and the CG height (the sprung
    mass's h_s and the unsprung masses at the wheel centres), each off by its error."""
    import importlib

    mod = importlib.import_module(f"vehiclemodels.parameters_vehicle{vehicle}")
    p = getattr(mod, f"parameters_vehicle{vehicle}")()
    mass = p.m * (1.0 + mass_error)
    cg = (p.m_s * p.h_s + (p.m_uf + p.m_ur) * p.R_w) / p.m
    wb = p.a + p.b
    # what a weighbridge reads under the front axle: the sprung mass's share (a, b are its
    # CG's distances) and the front unsprung mass (the whole car's mass split by b / L put
    # vehicle 1's front axle 2.3 % high and its rear 3.8 % low on top of the mass error)
    front = (p.m_s * p.b / wb + p.m_uf) * (1.0 + mass_error)
    drive = {1.0: "FWD", 0.0: "RWD"}.get(float(p.T_se), "AWD")  # engine torque's front share
    return (
        f'name = "cr{vehicle}_drive"\n'
        f"mass = {mass:.1f}\n"
        f"front_axle_mass = {front:.1f}\n"
        f"rear_axle_mass = {mass - front:.1f}\n"
        f"cg_height = {cg * (1.0 + cg_error):.3f}\n"
        f"wheelbase = {wb:.3f}\n"
        f"track_front = {p.T_f:.3f}\n"
        f"track_rear = {p.T_r:.3f}\n"
        f"rolling_radius = {p.R_w:.3f}\n"
        f'drive = "{drive}"\n'
        f"steering_ratio = {STEERING_RATIO}\n"
    )


def calibrate(
    vehicle: int, folder: Path, errors: tuple[float, float] = (MASS_ERROR, CG_ERROR)
) -> Path:
    """The vehicle file ``vecu identify --drive`` writes from the calibration drives' logs."""
    from vecu.tools.cli import main as vecu

    logs = []
    for scenario in DRIVES:
        log = folder / f"{scenario}{vehicle}.log"
        EmbeddedRun(scenario, vehicle=vehicle, sensors="realistic", log_path=log).run()
        logs.append(str(log))
    sheet = folder / f"sheet{vehicle}.toml"
    sheet.write_text(sheet_for(vehicle, *errors))
    out = folder / f"cr{vehicle}_drive.toml"
    with contextlib.redirect_stdout(io.StringIO()):
        rc = vecu(["identify", "--drive", *logs, "--sheet", str(sheet), "-o", str(out)])
    if rc != 0:
        raise RuntimeError(f"vecu identify --drive exited {rc} for vehicle {vehicle}")
    return out


def run(
    vehicles: tuple[int, ...],
    scenarios: tuple[str, ...],
    folder: Path,
    errors: tuple[float, float] = (MASS_ERROR, CG_ERROR),
) -> dict:
    cells = []
    for vehicle in vehicles:
        drive_file = calibrate(vehicle, folder, errors)
        files = {"ekf drive": (str(drive_file), "ekf"),
                 "ekf truth": (observer_params_for(vehicle), "ekf"),
                 "paper": (observer_params_for(vehicle), "paper")}  # fmt: skip
        for scenario in scenarios:
            for column, (params, mode) in files.items():
                t0 = time.perf_counter()
                res = run_modes(scenario, vehicle, "realistic", 0, (mode,), params=params)
                cells.append({"vehicle": vehicle, "scenario": scenario, "column": column,
                              "metrics": res[mode]["metrics"],
                              "wall_s": round(time.perf_counter() - t0, 1)})  # fmt: skip
                print(f"vehicle {vehicle} {scenario} {column}: done", file=sys.stderr)
    return {"cells": cells, "worst": worst(cells, vehicles)}


def worst(cells: list[dict], vehicles: tuple[int, ...]) -> dict:
    out: dict = {}
    for vehicle in vehicles:
        for column in COLUMN_NAMES:
            row = {}
            for key, _, _ in COLUMNS:
                vals = [c["metrics"].get(key) for c in cells
                        if c["vehicle"] == vehicle and c["column"] == column]  # fmt: skip
                vals = [v for v in vals if v is not None and math.isfinite(v)]
                row[key] = max(vals) if vals else None
            out[f"{vehicle}|{column}"] = row
    return out


def markdown(result: dict, vehicles: tuple[int, ...]) -> str:
    err = result.get("sheet_errors", {"mass": MASS_ERROR, "cg_height": CG_ERROR})
    head = "| vehicle | column | " + " | ".join(t for _, t, _ in COLUMNS) + " |"
    lines = [
        "# Drive-calibrated against truth-calibrated",
        "",
        "Generated by `python -m vecu.tools.bench.drive_calibration`; do not edit by hand. The "
        f"sheet's mass {err['mass']:+.0%}, CG height {err['cg_height']:+.0%}; worst case over "
        f"the scenarios {', '.join(sorted({c['scenario'] for c in result['cells']}))}; "
        f"multi-body plant, realistic sensors, seed 0; calibration drives {', '.join(DRIVES)}.",
        "",
        head,
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    w = result["worst"]
    for vehicle in vehicles:
        for column in (*COLUMN_NAMES, "drive / truth"):
            cells = []
            for key, _, fmt in COLUMNS:
                if column == "drive / truth":
                    a, b = w[f"{vehicle}|ekf drive"][key], w[f"{vehicle}|ekf truth"][key]
                    cells.append(f"{a / b:.2f}x" if a is not None and b else "-")
                else:
                    v = w[f"{vehicle}|{column}"][key]
                    cells.append(fmt.format(v) if v is not None else "-")
            lines.append(f"| {vehicle} | {column} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m vecu.tools.bench.drive_calibration",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("out", type=Path, help="the JSON to write")
    ap.add_argument("--vehicles", default="1,2")
    ap.add_argument("--scenarios", default=",".join(TEST))
    ap.add_argument("--md", type=Path, default=None)
    ap.add_argument("--mass-error", type=float, default=MASS_ERROR, help="the sheet's mass error")
    ap.add_argument("--cg-error", type=float, default=CG_ERROR, help="the sheet's CG height error")
    a = ap.parse_args(argv)
    try:
        vehicles = tuple(int(v) for v in a.vehicles.split(","))
    except ValueError:
        ap.error(f"--vehicles {a.vehicles!r}: give CommonRoad vehicle numbers, e.g. 1,2")
    scenarios = tuple(s for s in a.scenarios.split(",") if s)
    with tempfile.TemporaryDirectory(prefix="vecu-drivecal-") as tmp:
        result = run(vehicles, scenarios, Path(tmp), (a.mass_error, a.cg_error))
    result["sheet_errors"] = {"mass": a.mass_error, "cg_height": a.cg_error}
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    md = markdown(result, vehicles)
    (a.md or a.out.with_suffix(".md")).write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
