"""Integrity bench (SPEC 5, "VALID means right"): every case of the sensor fault catalogue.

For each catalogue fault (``plant.sensors.faults.catalogue()``, onset 2 s) x scenario (the
accuracy bench's test set) x CommonRoad vehicle (1, 2) x observer mode, one lockstep run on the
multi-body plant with realistic sensors (seed 0, or ``--seeds N``: 0..N-1), and the fault-free
run of each (scenario, vehicle, mode, seed) as its reference (fault ``"none"``). Runs are
independent, one per worker task (at most 2 worker processes). Figures of a faulty row:

    detect_s       [s]  first cycle at or after the onset with SENSOR_FAULT = 1, minus the
                        onset; None: never flagged
    blamed              ECU_DIAG reasons (``tools.rig.embedded.DIAG_NAMES``) set in the
                        ``BLAME_WINDOW_S`` (1 s) from that cycle on (``valid_metrics.detection``)
    expected            the reasons that name the faulty sensor (``expected_reasons``)
    blame_right         some expected reason is among those blamed (None: not detected);
                        ``blamed_other``: the blamed reasons not expected
    availability   [-]  per estimate group, share of the cycles from the onset on sent VALID
    valid               ``valid_metrics`` of the run (figures over what was sent VALID);
                        ``ref_valid`` the same of the fault-free reference
    ratio          [-]  per figure of ``FIGURES``: faulty / fault-free (inf if the reference
                        is 0 and the faulty run is not; JSON null)
    verdict             per figure: OK if faulty <= ``TOLERANCE`` (1.5) x fault-free or
                        <= the SPEC goal (``tools.rig.metrics.GOALS``), MISS otherwise, "-" if
                        nothing of that figure was sent VALID
    misses              the MISS figures
Every row (the references too): ``false_alarm_share`` [-] share of cycles with SENSOR_FAULT
= 1 and ``not_valid_share`` [-] per estimate, the share of cycles not VALID from its own
first VALID cycle (the start-up) on; on a fault-free run both are false alarms.

    python -m vecu.tools.bench.integrity OUT.json [--md docs/INTEGRITY.md] [--readme README.md]
        [--quick] [--faults a,b] [--workers 2] [--duration S] [--seeds N] [--modes a,b]

``--quick``: paper_braking_in_turn, vehicle 2, ekf and paper modes. Writes OUT.json (settings,
git commit, one row per (fault, scenario, vehicle, mode)), a Markdown report (``--md``,
default: OUT with .md; one row per (fault, mode), worst over scenarios and vehicles) and, with
``--readme``, that table between the README's ``<!-- integrity:begin -->`` and
``<!-- integrity:end -->`` markers. One line per finished run on stderr. Not a test.
The judgement of a row is ``integrity_verdict``'s, the tables ``integrity_tables``'.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from vecu.plant.sensors.faults import catalogue
from vecu.tools.bench.integrity_tables import markdown, summary_table, update_readme
from vecu.tools.bench.integrity_verdict import NONE, TOLERANCE, compare, expected_reasons
from vecu.tools.bench.valid_metrics import (
    BLAME_WINDOW_S,
    EPS_S,
    availability,
    detection,
    not_valid_share,
    sensor_fault_share,
    valid_metrics,
)
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_output_file, write_json, write_text
from vecu.tools.identify.sets import TEST
from vecu.tools.rig.metrics import GOALS

MODES = ("ekf", "paper", "extended")
VEHICLES = (1, 2)
QUICK = {"scenarios": ("paper_braking_in_turn",), "vehicles": (2,), "modes": ("ekf", "paper")}
MAX_WORKERS = 2  # the machine's cores


def measure(
    fault: str, scenario: str, vehicle: int, mode: str, seed: int = 0, duration: float | None = None
) -> dict[str, Any]:
    """One run (in a worker process): its row without the comparison with the reference."""
    from vecu.ecu.observer import MODE_NAMES
    from vecu.plant.sensors.config import SensorConfig
    from vecu.tools.rig.embedded import EmbeddedRun

    faults = () if fault == NONE else catalogue()[fault]
    t0 = time.perf_counter()
    run = EmbeddedRun(scenario, seed=seed, sensors=SensorConfig(faults=faults), truth=True,
                      mode=MODE_NAMES.index(mode), vehicle=vehicle, duration=duration,
                      bus="lockstep")  # fmt: skip
    res = run.run()
    row: dict[str, Any] = {"fault": fault, "scenario": scenario, "vehicle": vehicle,
                           "mode": mode, "seed": seed, "kinds": [f.kind for f in faults],
                           "cycles": int(res.t.size), "sim_s": res.sim_s,
                           "valid": valid_metrics(res),
                           "false_alarm_share": sensor_fault_share(res),
                           "not_valid_share": not_valid_share(res), "error": None}  # fmt: skip
    if faults:
        onset = min(f.onset for f in faults)
        expected = expected_reasons(faults)
        row |= {"onset_s": onset, "expected": list(expected)}
        row |= detection(res.t, res.sensor_fault, res.diag, onset, expected)
        row["availability"] = availability(res, onset - EPS_S)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _warm(modes: Iterable[str]) -> None:
    """Compile (or load) the kernels once here, not in two workers at once."""
    for mode in modes:
        measure(NONE, QUICK["scenarios"][0], QUICK["vehicles"][0], mode, duration=0.05)


def git_commit() -> dict[str, Any]:
    """The checkout's commit and whether its tracked files differ from it."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, timeout=30, check=True).stdout.strip()  # fmt: skip
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                capture_output=True, text=True, timeout=30).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": head, "dirty": bool(status.strip())}


def _line(row: dict[str, Any]) -> str:
    head = f"{row['fault']} {row['scenario']} v{row['vehicle']} {row['mode']}"
    if row.get("error"):
        return f"{head}: error {row['error']}"
    if row["fault"] == NONE:
        return f"{head}: SENSOR_FAULT {100 * row['false_alarm_share']:.2f} % of cycles"
    if row["detect_s"] is None:
        return f"{head}: not flagged"
    right = "right" if row["blame_right"] else "WRONG"
    return f"{head}: flagged +{row['detect_s']:.2f} s, blame {right} {row['blamed']}"


def _key(row: dict[str, Any]) -> tuple:
    return row["fault"], row["scenario"], row["vehicle"], row["mode"], row.get("seed", 0)


def run(
    out_path: str | Path | None = None,
    faults: tuple[str, ...] | None = None,
    scenarios: tuple[str, ...] = TEST,
    vehicles: tuple[int, ...] = VEHICLES,
    modes: tuple[str, ...] = MODES,
    seeds: tuple[int, ...] = (0,),
    duration: float | None = None,
    workers: int = MAX_WORKERS,
    md_path: str | Path | None = None,
    readme: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Every (fault, scenario, vehicle, mode, seed) and its reference (the same but the fault);
    writes what paths are given."""
    names = tuple(catalogue()) if faults is None else faults
    tasks = [(f, s, v, m, seed) for f in (NONE, *names) for s in scenarios for v in vehicles
             for m in modes for seed in seeds]  # fmt: skip
    _warm(modes)
    rows: list[dict[str, Any]] = []
    with cf.ProcessPoolExecutor(max_workers=max(1, min(workers, MAX_WORKERS))) as ex:
        futures = {ex.submit(measure, *t, duration): t for t in tasks}
        try:
            for fut in cf.as_completed(futures):
                f, s, v, m, seed = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # one run that cannot run is recorded, the rest go on
                    row = {"fault": f, "scenario": s, "vehicle": v, "mode": m, "seed": seed,
                           "error": f"{type(exc).__name__}: {exc}"}  # fmt: skip
                rows.append(row)
                if progress is not None:
                    progress(f"integrity [{len(rows)}/{len(tasks)}] {_line(row)}")
        except BaseException:
            ex.shutdown(wait=True, cancel_futures=True)
            raise
    order = {t: i for i, t in enumerate(tasks)}
    rows.sort(key=lambda r: order[_key(r)])
    refs = {_key(r)[1:]: r for r in rows if r["fault"] == NONE}
    for r in rows:
        if r["fault"] != NONE and not r.get("error"):
            r |= compare(r, refs.get(_key(r)[1:]))
    result = {
        "settings": {"model": "mb", "sensors": "realistic", "seeds": list(seeds), "bus": "lockstep",
                     "duration": duration, "faults": list(names), "scenarios": list(scenarios),
                     "vehicles": list(vehicles), "modes": list(modes), "tolerance": TOLERANCE,
                     "goals": GOALS, "blame_window_s": BLAME_WINDOW_S} | git_commit(),
        "rows": rows,
    }  # fmt: skip
    if out_path is not None:
        write_json(out_path, result)
        write_text(md_path or Path(out_path).with_suffix(".md"), markdown(result))
    if readme is not None:
        update_readme(readme, result)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vecu.tools.bench.integrity", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("out", help="JSON output path")
    ap.add_argument("--md", default=None, help="Markdown output (default: OUT with .md)")
    ap.add_argument("--readme", default=None, help="README whose integrity block to update")
    ap.add_argument("--quick", action="store_true", help=f"only {QUICK}")
    ap.add_argument("--faults", default=None, help="catalogue cases (default: all)")
    ap.add_argument("--workers", type=int, default=MAX_WORKERS, choices=range(1, 3))
    ap.add_argument("--duration", type=float, default=None, help="[s] cap on every scenario")
    ap.add_argument("--seeds", type=int, default=1, help="sensor seeds 0..N-1 (default 1: seed 0)")
    ap.add_argument("--modes", default=",".join(MODES), help=f"of {', '.join(MODES)}")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        faults = tuple(f for f in args.faults.split(",") if f) if args.faults else None
        unknown = [f for f in faults or () if f not in catalogue()]
        if unknown:
            raise UserError(f"--faults: {', '.join(unknown)} not in the catalogue; its cases "
                            f"are {', '.join(catalogue())}")  # fmt: skip
        modes = tuple(m for m in args.modes.split(",") if m)
        if not modes or any(m not in MODES for m in modes):
            raise UserError(f"--modes {args.modes!r}: give some of {', '.join(MODES)}")
        if not 1 <= args.seeds <= 100:
            raise UserError(f"--seeds must be a count from 1 to 100, got {args.seeds}")
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise UserError(f"--duration must be a number of seconds > 0, got {args.duration}")
        check_output_file(args.out, "OUT")
        check_output_file(args.md or Path(args.out).with_suffix(".md"), "--md")
        if args.readme is not None:
            update_readme(args.readme, None)  # markers there, file writable: before the runs
    except (UserError, ValueError, OSError) as exc:
        sys.stderr.write(f"python -m vecu.tools.bench.integrity: {exc}\n")
        return 2
    sel = QUICK if args.quick else {"modes": modes}
    res = run(args.out, faults, workers=args.workers, duration=args.duration, md_path=args.md,
              readme=args.readme, progress=lambda s: sys.stderr.write(s + "\n"),
              seeds=tuple(range(args.seeds)),
              **sel)  # fmt: skip
    sys.stdout.write(summary_table(res) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
