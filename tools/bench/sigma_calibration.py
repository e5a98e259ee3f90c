"""The ekf's stated 1-sigma against its real errors: fit on TRAINING, coverage on TEST (issue 21).

The ekf's covariance is conservative by construction (hand-inflated sigmas for its coloured
tire pseudo-measurements): sqrt(P) covers 87-100 % of the errors instead of 68 %. The ECU
states ``sigma = sqrt((A sqrt(P))^2 + (B |Fx|)^2)`` per class (B for Fy only: see
``ecu.observer.sigma``); this bench measures how often ``|error| <= sigma`` over the cycles
sent valid.

    python -m vecu.tools.bench.sigma_calibration OUT.json [--fit] [--vehicles 1,2] [--md OUT.md]
        [--keep DIR]

Each scenario of ``tools.identify.sets`` (TRAINING, and TEST that no tuning saw) runs once per
vehicle on the multi-body plant, realistic sensors, seed 0, ekf mode. With ``--fit`` the
constants (A, B) are fitted on TRAINING: per class, coverage 68.3 % over all cycles and,
for the lateral forces' coupling term, each run's coverage as near it as B can make it; they
are printed to paste into ``ecu/observer/sigma.py``. Without, the shipped constants are
scored: OUT.json holds, per set and estimate (and pooled per class), the coverage within 1
and 2 sigma, the lowest and highest coverage of a run, and the median sigma. ``--keep DIR`` keeps
the collected errors (DIR/training.npz, DIR/test.npz) and reads them back on the next call
(a refit without the runs). Not a test: figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from vecu.ecu.observer import MODE_NAMES
from vecu.ecu.observer import sigma as sg
from vecu.ecu.observer import slots as ob
from vecu.tools.identify.sets import TEST, TRAINING
from vecu.tools.rig.embedded import EmbeddedRun

WHEELS = ("FL", "FR", "RL", "RR")
TARGET = 0.683  # the share of a normal distribution within 1 sigma


def _columns() -> list[tuple[str, str, int, int, int]]:
    """(class, estimate name, raw SD slot, stated sigma slot, coupled x slot or -1)."""
    cols = [
        ("VX", "vx", ob.SD_VX, ob.SIGMA_VX, -1),
        ("VY", "vy", ob.SD_VY, ob.SIGMA_VY, -1),
        ("R", "yaw_rate", ob.SD_R, ob.SIGMA_R, -1),
    ]
    for q, name, sd, st in (
        ("FX", "fx", ob.SD_FX, ob.SIGMA_FX),
        ("FY", "fy", ob.SD_FY, ob.SIGMA_FY),
        ("T", "torque", ob.SD_T, ob.SIGMA_T),
    ):
        for k, w in enumerate(WHEELS):
            cls = f"{q}_{'F' if k < 2 else 'R'}"
            cols.append(
                (cls, f"{name}_{w}", sd + k, st + k, ob.FX + k if cls in sg.COUPLED else -1)
            )
    return cols


FIELDS = ("e", "sd", "feat", "sigma", "run")


def collect(scenarios, vehicles) -> dict[str, dict[str, np.ndarray]]:
    """{estimate: {"e": |error|, "sd": sqrt(P), "feat": |Fx| (coupled classes, else 0),
    "sigma": as the ECU stated it, "run": the run's index}} over the cycles sent valid."""
    cols = _columns()
    parts: dict[str, dict[str, list]] = {}
    for i, (scen, veh) in enumerate((s, v) for s in scenarios for v in vehicles):
        run = EmbeddedRun(
            scen, mode=MODE_NAMES.index("ekf"), vehicle=veh, bus="lockstep", sensors="realistic"
        )
        y, x, inner, rows = run.ecu.y, run.ecu.x, run.cycle, []

        def cycle(k, t, inner=inner, y=y, x=x, rows=rows):
            inner(k, t)
            rows.append([v for _, _, a, b, f in cols for v in (y[a], y[b], x[f] if f >= 0 else 0)])

        run.cycle = cycle
        res = run.run()
        vals = np.asarray(rows, dtype=float)[: res.t.size]
        for j, (_, name, _, _, _) in enumerate(cols):
            if name not in res.est:
                continue
            err = res.est[name] - res.truth[name]
            sd, st, feat = vals[:, 3 * j], vals[:, 3 * j + 1], np.abs(vals[:, 3 * j + 2])
            ok = np.isfinite(err) & np.isfinite(sd) & (res.valid > 0)
            d = parts.setdefault(name, {f: [] for f in FIELDS})
            for f, v in zip(FIELDS, (np.abs(err), sd, feat, st, np.full(err.size, i)), strict=True):
                d[f].append(v[ok])
        print(f"  {scen} vehicle {veh}: {res.t.size} cycles", file=sys.stderr, flush=True)
    return {c: {k: np.concatenate(v) for k, v in d.items()} for c, d in parts.items()}


def collect_kept(name: str, scenarios, vehicles, keep: Path | None):
    """``collect``, or what an earlier call kept in KEEP/NAME.npz (its sigma recomputed with
    the shipped constants, so that a refit is scored without the runs)."""
    path = keep / f"{name}.npz" if keep else None
    if path is not None and path.exists():
        flat = np.load(path)
        data: dict[str, dict[str, np.ndarray]] = {}
        for key in flat.files:
            est, field = key.split("/")
            data.setdefault(est, {})[field] = flat[key]
        by_name = {n: c for c, n, *_ in _columns()}
        for est, d in data.items():
            a, b = sg.CONSTANTS[by_name[est]]
            d["sigma"] = np.sqrt((a * d["sd"]) ** 2 + (b * d["feat"]) ** 2)
        return data
    data = collect(scenarios, vehicles)
    if path is not None:
        keep.mkdir(parents=True, exist_ok=True)
        np.savez(path, **{f"{c}/{f}": v for c, d in data.items() for f, v in d.items()})
    return data


def by_class(data: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
    """The estimates pooled per class (the four wheels of an axle are one class)."""
    out: dict[str, dict[str, list]] = {}
    for c, name, *_ in _columns():
        if name in data:
            d = out.setdefault(c, {f: [] for f in FIELDS})
            for f in FIELDS:
                d[f].append(data[name][f])
    return {c: {f: np.concatenate(v) for f, v in d.items()} for c, d in out.items()}


def coverage(e: np.ndarray, sigma: np.ndarray, n: float = 1.0) -> float:
    return float(np.mean(e <= n * sigma)) if e.size else float("nan")


def _per_run(d: dict[str, np.ndarray], s: np.ndarray) -> np.ndarray:
    runs = np.unique(d["run"])
    return np.array([coverage(d["e"][d["run"] == r], s[d["run"] == r]) for r in runs])


def fit(d: dict[str, np.ndarray], coupled: bool) -> tuple[float, float]:
    """(A, B) of one class: coverage TARGET over all cycles; with a coupling term, the B
    whose runs' coverages stray least from TARGET."""
    e, sd, feat = d["e"], d["sd"], d["feat"]
    best = (np.inf, 0.0, 0.0)
    for b in np.linspace(0.0, 0.5, 51) if coupled else (0.0,):
        a_lo, a_hi = 0.0, 5.0  # coverage grows with A: bisection
        for _ in range(40):
            a = 0.5 * (a_lo + a_hi)
            ok = coverage(e, np.sqrt((a * sd) ** 2 + (b * feat) ** 2)) < TARGET
            a_lo, a_hi = (a, a_hi) if ok else (a_lo, a)
        s = np.sqrt((a * sd) ** 2 + (b * feat) ** 2)
        miss = float(np.mean((_per_run(d, s) - TARGET) ** 2))
        if miss < best[0]:
            best = (miss, a, float(b))
    return float(best[1]), best[2]


def score(data: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, float]]:
    out = {}
    for name, d in data.items():
        e, s = d["e"], d["sigma"]
        runs = _per_run(d, s)
        out[name] = {
            "cycles": int(e.size),
            "within_1_sigma": coverage(e, s),
            "within_2_sigma": coverage(e, s, 2.0),
            "runs_min": float(runs.min()),
            "runs_max": float(runs.max()),
            "within_1_raw_sd": coverage(e, d["sd"]),
            "median_sigma": float(np.median(s)) if s.size else float("nan"),
        }
    return out


def markdown(result: dict) -> str:
    lines = [
        "# The ekf's stated 1-sigma against its errors",
        "",
        "Written by `python -m vecu.tools.bench.sigma_calibration docs/sigma.json --md "
        "docs/SIGMA.md`."
        " Multi-body plant, realistic sensors, seed 0, ekf mode, vehicles "
        f"{', '.join(map(str, result['vehicles']))}, the cycles sent valid. The ECU states "
        "sigma = sqrt((A sqrt(P))^2 + (B |Fx|)^2) per class (`ecu/observer/sigma.py`; y[SIGMA_*],"
        " and `vecu run`'s estimates.csv columns sigma_*); (A, B) were fitted on the training "
        "set, the test set's scenarios no fit saw. A normal error is within 1 sigma in 68 % of "
        "cycles and within 2 sigma in 95 %.",
        "",
        "| class | A | B (per N of the wheel's Fx) |",
        "|---|---|---|",
        *[f"| {c} | {a:.3f} | {b:.3f} |" for c, (a, b) in result["constants"].items()],
        "",
        "Pooled per class:",
        "",
        "| set | class | cycles | within 1 sigma | within 2 sigma | runs: lowest, highest "
        "| within raw sqrt(P) | median sigma |",
        "|---|---|---|---|---|---|---|---|",
        *[
            f"| {name} | {c} | {r['cycles']} | {r['within_1_sigma']:.2f} "
            f"| {r['within_2_sigma']:.2f} | {r['runs_min']:.2f}, {r['runs_max']:.2f} "
            f"| {r['within_1_raw_sd']:.2f} | {r['median_sigma']:.3g} |"
            for name in ("training", "test")
            for c, r in result[f"{name}_classes"].items()
        ],
        "",
        "Per estimate:",
        "",
        "| set | estimate | cycles | within 1 sigma | within 2 sigma | runs: lowest, highest "
        "| within raw sqrt(P) | median sigma |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in ("training", "test"):
        for est, r in result[name].items():
            lines.append(
                f"| {name} | {est} | {r['cycles']} | {r['within_1_sigma']:.2f} "
                f"| {r['within_2_sigma']:.2f} | {r['runs_min']:.2f}, {r['runs_max']:.2f} "
                f"| {r['within_1_raw_sd']:.2f} | {r['median_sigma']:.3g} |"
            )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="the JSON to write")
    ap.add_argument("--fit", action="store_true", help="fit (A, B) on TRAINING and print them")
    ap.add_argument("--vehicles", default="1,2", help="CommonRoad vehicles (default 1,2)")
    ap.add_argument("--md", type=Path, help="the Markdown table (default: OUT with .md)")
    ap.add_argument("--keep", type=Path, help="keep the collected errors here (and reuse them)")
    args = ap.parse_args(argv)
    vehicles = [int(v) for v in args.vehicles.split(",")]
    print("training set:", file=sys.stderr)
    train = collect_kept("training", TRAINING, vehicles, args.keep)
    if args.fit:
        fitted = {c: fit(d, c in sg.COUPLED) for c, d in by_class(train).items()}
        for cls, (a, b) in fitted.items():
            print(f'    "{cls}": ({a:.3f}, {b:.3f}),')
        return 0
    print("test set:", file=sys.stderr)
    test = collect_kept("test", TEST, vehicles, args.keep)
    result = {"vehicles": vehicles, "constants": sg.CONSTANTS,
              "training": score(train), "test": score(test),
              "training_classes": score(by_class(train)),
              "test_classes": score(by_class(test))}  # fmt: skip
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    md = args.md or args.out.with_suffix(".md")
    md.write_text(markdown(result))
    print(f"wrote {args.out}, {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
