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

from vecu.plant.sensors.faults import SensorFault, catalogue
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
from vecu.tools.rig.embedded import DIAG_NAMES
from vecu.tools.rig.metrics import GOALS

NONE = "none"  # the fault-free reference
MODES = ("ekf", "paper", "extended")
VEHICLES = (1, 2)
QUICK = {"scenarios": ("paper_braking_in_turn",), "vehicles": (2,), "modes": ("ekf", "paper")}
MAX_WORKERS = 2  # the machine's cores
TOLERANCE = 1.5  # a VALID figure may grow to 1.5 x its fault-free value (SPEC 5)
# (metric key, column title) of the figures compared with the fault-free run
FIGURES = (
    ("vx_max_abs_err", "Vx"),
    ("vy_max_abs_err", "Vy"),
    ("yaw_max_abs_err_deg", "yaw"),
    ("fx_rel_rms_err", "Fx"),
    ("fy_rel_rms_err", "Fy"),
    ("fz_max_abs_err_daN", "Fz"),
    ("torque_rms_err", "T"),
)
BEGIN, END = "<!-- integrity:begin -->", "<!-- integrity:end -->"
_WS = tuple(n for n in DIAG_NAMES if n.startswith("WS_FAULT_"))
_GYRO = ("GYRO_FAULT", "GYRO_OFFSET_RANGE")
_ACCEL = ("ACCEL_FAULT", "AX_OFFSET_RANGE", "AY_OFFSET_RANGE")
SENDER_REASONS = {"abs": _WS, "imu": _GYRO + _ACCEL, "sas": ("STEER_FAULT",)}


def expected_reasons(faults: Iterable[SensorFault]) -> tuple[str, ...]:
    """The ECU_DIAG reasons that blame the sensor each fault hits."""
    out: list[str] = []
    for f in faults:
        head = f.kind.split("_")[0]
        if head == "wheel":
            out += [f"WS_FAULT_{w}" for w in f.wheels]
        elif head == "delay":
            out += SENDER_REASONS[f.sender]
        else:
            out += {"steer": ("STEER_FAULT",), "gyro": _GYRO, "imu": _ACCEL,
                    "ax": ("ACCEL_FAULT", "AX_OFFSET_RANGE"),
                    "ay": ("ACCEL_FAULT", "AY_OFFSET_RANGE")}[head]  # fmt: skip
    return tuple(dict.fromkeys(out))


def ratio(faulty: float | None, fault_free: float | None) -> float | None:
    """faulty / fault-free (None if either is missing; inf over a fault-free 0)."""
    if faulty is None or fault_free is None:
        return None
    if fault_free == 0.0:
        return 1.0 if faulty == 0.0 else math.inf
    return faulty / fault_free


def verdict(key: str, faulty: float | None, fault_free: float | None) -> str:
    """OK, MISS or "-" for one figure (module docstring)."""
    if faulty is None:
        return "-"
    if fault_free is not None and faulty <= TOLERANCE * fault_free:
        return "OK"
    return "OK" if key in GOALS and faulty <= GOALS[key] else "MISS"


def compare(row: dict[str, Any], ref: dict[str, Any] | None) -> dict[str, Any]:
    """``ref_valid``, ``ratio``, ``verdict``, ``misses`` of a faulty row against its reference."""
    fv, rv = row.get("valid") or {}, (ref or {}).get("valid") or {}
    ratios = {k: ratio(fv.get(k), rv.get(k)) for k, _ in FIGURES}
    verdicts = {k: verdict(k, fv.get(k), rv.get(k)) for k, _ in FIGURES}
    misses = [k for k, _ in FIGURES if verdicts[k] == "MISS"]
    return {"ref_valid": rv, "ratio": ratios, "verdict": verdicts, "misses": misses}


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


# --- the tables ----------------------------------------------------------------------------
def _cells(result: dict[str, Any], fault: str, mode: str) -> list[dict[str, Any]]:
    return [r for r in result["rows"] if r["fault"] == fault and r["mode"] == mode]


def _worst(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return max(vals) if vals else None


def summary(result: dict[str, Any], fault: str, mode: str) -> dict[str, Any]:
    """One (fault, mode) over scenarios and vehicles: counts, worst time, worst ratios, MISSes."""
    cells = [r for r in _cells(result, fault, mode) if not r.get("error")]
    det = [r for r in cells if r["detect_s"] is not None]
    misses = {k: sum(k in r["misses"] for r in cells) for k, _ in FIGURES}
    return {"cells": len(cells), "errors": len(_cells(result, fault, mode)) - len(cells),
            "detected": len(det), "worst_detect_s": _worst(r["detect_s"] for r in det),
            "blame_right": sum(bool(r["blame_right"]) for r in det),
            "worst_ratio": {k: _worst(r["ratio"][k] for r in cells) for k, _ in FIGURES},
            "misses": {k: n for k, n in misses.items() if n}}  # fmt: skip


def _modes(result: dict[str, Any]) -> list[str]:
    return [m for m in result["settings"]["modes"] if any(r["mode"] == m for r in result["rows"])]


def summary_table(result: dict[str, Any]) -> str:
    """One row per (fault, mode), worst over scenarios and vehicles; bold: a ratio with a MISS."""
    title = dict(FIGURES)
    head = ["fault", "mode", "detected", "worst t s", "blame right"]
    head += [f"{t} x" for _, t in FIGURES] + ["MISS"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for fault in result["settings"]["faults"]:
        for mode in _modes(result):
            s = summary(result, fault, mode)
            n, d = s["cells"], s["detected"]
            row = [fault, mode, f"{d}/{n}", _fmt(s["worst_detect_s"]), f"{s['blame_right']}/{d}"]
            for k, _t in FIGURES:
                text = _fmt(s["worst_ratio"][k])
                row.append(f"**{text}**" if k in s["misses"] else text)
            miss = [f"{title[k]} {c}/{n}" for k, c in s["misses"].items()]
            miss += [f"{s['errors']} failed"] if s["errors"] else []
            lines.append("| " + " | ".join([*row, ", ".join(miss) or "-"]) + " |")
    return "\n".join(lines)


def reference_table(result: dict[str, Any]) -> str:
    """False alarms of the fault-free runs per mode (worst over scenarios and vehicles)."""
    lines = ["| mode | fault-free runs | SENSOR_FAULT, share of cycles | "
             "not VALID beyond start-up, worst estimate |", "|---|---|---|---|"]  # fmt: skip
    for mode in _modes(result):
        refs = [r for r in _cells(result, NONE, mode) if not r.get("error")]
        fa = _worst(r["false_alarm_share"] for r in refs)
        nv = max(((v, k) for r in refs for k, v in r["not_valid_share"].items()), default=None)
        worst = "-" if nv is None else _share(nv[0]) + (f" ({nv[1]})" if nv[0] else "")
        lines.append(f"| {mode} | {len(refs)} | {_share(fa)} | {worst} |")
    return "\n".join(lines)


def _share(v: float | None) -> str:
    return "-" if v is None else ("0" if v == 0 else f"{v:.1e}")


def _fmt(v: float | None, fmt: str = "{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _key(row: dict[str, Any]) -> tuple:
    return row["fault"], row["scenario"], row["vehicle"], row["mode"], row.get("seed", 0)


def _seeds_text(st: dict[str, Any]) -> str:
    seeds = st.get("seeds", [st.get("seed", 0)])
    return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {', '.join(map(str, seeds))}"


def _settings_text(result: dict[str, Any]) -> str:
    st = result["settings"]
    commit = (st.get("commit") or "?")[:10] + (" + local changes" if st.get("dirty") else "")
    vehicles = ", ".join(map(str, st["vehicles"]))
    return (f"Scenarios {', '.join(st['scenarios'])}; vehicles {vehicles}; multi-body plant, "
            f"realistic sensors, {_seeds_text(st)}, faults from 2 s; commit {commit}. Ratio: a "
            "figure over what was sent VALID, faulty / fault-free run; bold: above "
            f"{TOLERANCE:g}x and the SPEC goal in some cell (MISS, cells counted).")  # fmt: skip


def markdown(result: dict[str, Any]) -> str:
    parts = ["# Integrity under the sensor fault catalogue", "",
             "Generated by `python -m vecu.tools.bench.integrity`; do not edit by hand. "
             + _settings_text(result), "", "## Per fault and mode", "", summary_table(result),
             "", "## Fault-free runs: false alarms", "", reference_table(result), "",
             "## Every run", ""]  # fmt: skip
    head = ["fault", "scenario", "vehicle", "mode", "t s", "blamed", "right", "VALID after onset"]
    parts += ["| " + " | ".join([*head, "MISS"]) + " |", "|" + "---|" * (len(head) + 1)]
    for r in result["rows"]:
        if r["fault"] == NONE:
            continue
        if r.get("error"):
            parts.append(f"| {r['fault']} | {r['scenario']} | {r['vehicle']} | {r['mode']} | "
                         f"error: {r['error']} |||||")  # fmt: skip
            continue
        avail = min(r["availability"].items(), key=lambda kv: kv[1])
        row = [r["fault"], r["scenario"], str(r["vehicle"]), r["mode"], _fmt(r["detect_s"]),
               " ".join(r["blamed"]) or "-", {True: "yes", False: "no"}.get(r["blame_right"], "-"),
               f"min {avail[1]:.2f} ({avail[0]})", ", ".join(r["misses"]) or "-"]  # fmt: skip
        parts.append("| " + " | ".join(row) + " |")
    return "\n".join(parts) + "\n"


def render_readme(result: dict[str, Any]) -> str:
    """The README's integrity block (between the markers) for ``result``."""
    return "\n".join([BEGIN, "Produced by `python -m vecu.tools.bench.integrity` (every run: "
                      "docs/INTEGRITY.md). " + _settings_text(result), "", summary_table(result),
                      "", reference_table(result), END])  # fmt: skip


def update_readme(path: str | Path, result: dict[str, Any] | None) -> None:
    """Replace the README's block with ``result``'s (None: only check that it can be)."""
    text = Path(path).read_text(encoding="utf-8")
    if BEGIN not in text or END not in text.split(BEGIN, 1)[1]:
        raise ValueError(f"{path} has no {BEGIN} ... {END} block to fill")
    head, rest = text.split(BEGIN, 1)
    if result is None:
        check_output_file(path, "--readme")
    else:
        write_text(path, head + render_readme(result) + rest.split(END, 1)[1])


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
