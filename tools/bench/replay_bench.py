"""Replay speed, as JSON: whole processes with their start-up, or one long log in-process.

    python3 -m vecu.tools.bench.replay_bench --startup [--subaru LOG --subaru-dbc DBC]
                                  [--own-log LOG] [--repeat N] [--out OUT.json]
    python3 -m vecu.tools.bench.replay_bench LOG [--dbc DBC --mapping M] [--copies N]
                                  [--out OUT.json]

``--startup``: ``vecu replay`` as a user runs it, a fresh process each time (``python3 -m
tools.cli replay ...``; the console script adds only its launcher), on another car's log
(the Subaru log with its DBC and the shipped mapping: the repository's trimmed copy unless
``--subaru`` names the full one) and on a 60 s log of our own bus (``--own-log``, else made
by ``vecu run`` of a 60 s drive). Per case, after one run that warms numba's cache: ``repeat``
runs timed from outside (wall [s], start-up included; the real-time ratio is log seconds
over wall seconds) and ``repeat`` runs of ``replay_split`` (the same replay with clocks: the
interpreter's start, imports, kernel load, setup, decode, ECU loop, writing [s]); medians,
with every run's figures. Also ``vecu replay --help``'s wall.

``LOG``: the log repeated ``--copies`` times end to end (each copy shifted by its span: one
continuous recording; an hour of the 90 s Subaru log is 40 copies), replayed in this
process: wall, real-time ratio, frames per second, peak RSS.

A benchmark, not a test: on a shared 2-core box absolute times move 2-3x with the load;
compare ratios within one run.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SUBARU = ROOT / "tests" / "data" / "subaru-motec"
PARTS = ("python_start", "imports", "kernels", "setup", "decode", "ecu_loop", "writing")
OWN_S = 60.0  # [s] of our own log


def retime(src: Path, dst: Path, copies: int) -> tuple[int, float]:
    """(frames, seconds of log) of ``src`` (candump -L) repeated ``copies`` times."""
    lines = src.read_text().splitlines()
    t = [float(x[1 : x.index(")")]) for x in lines]
    span = (max(t) - min(t)) + (t[-1] - t[-2] if len(t) > 1 else 0.01)
    with dst.open("w") as f:
        for c in range(copies):
            off = span * c
            pairs = zip(t, lines, strict=True)
            f.writelines(f"({ti + off:.6f}{x[x.index(')') :]}\n" for ti, x in pairs)
    return len(lines) * copies, span * copies


def long_log(a: argparse.Namespace) -> dict:
    from vecu.tools.cli import main as vecu

    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "long.log"
        frames, log_s = retime(a.log, log, a.copies)
        args = ["replay", str(log), "--out", str(Path(d) / "out")]
        if a.mapping:
            args += ["--dbc", a.dbc, "--mapping", a.mapping]
        t0 = time.perf_counter()
        rc = vecu(args)
        wall = time.perf_counter() - t0
    return {
        "log": str(a.log),
        "copies": a.copies,
        "frames": frames,
        "log_s": round(log_s, 1),
        "wall_s": round(wall, 2),
        "realtime_factor": round(log_s / wall, 1),
        "frames_per_s": round(frames / wall),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "exit": rc,
    }


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _timed(argv: list[str]) -> tuple[float, int]:
    """(wall [s], exit status) of a fresh process."""
    t0 = time.perf_counter()
    rc = subprocess.run(argv, cwd=ROOT, env=_env(), capture_output=True, timeout=1800).returncode
    return time.perf_counter() - t0, rc


def _own_log(d: Path) -> Path:
    """A 60 s log of our bus: ``vecu run`` of the calibration drive, longer."""
    scen = (ROOT / "plant" / "scenarios" / "calibration_drive.toml").read_text()
    lines = [f"duration = {OWN_S}" if x.startswith("duration =") else x
             for x in scen.splitlines()]  # fmt: skip
    (d / "long_drive.toml").write_text("\n".join(lines) + "\n")
    out = d / "own"
    _timed([sys.executable, "-m", "vecu.tools.cli", "run", "--scenario", str(d / "long_drive.toml"),
            "--out", str(out), "--no-report", "--no-progress"])  # fmt: skip
    return out / "traffic.log"


def _case(name: str, replay: list[str], out: Path, repeat: int) -> dict:
    """The ``repeat`` runs of one case (after a warm-up run)."""
    plain = [sys.executable, "-m", "vecu.tools.cli", "replay", *replay, "--out", str(out)]
    warm, rc = _timed(plain)
    log_s = json.loads((out / "summary.json").read_text())["duration_s"] if rc == 0 else 0.0
    walls, splits = [], []
    for _ in range(repeat):
        walls.append(_timed(plain)[0])
        doc = out.parent / f"{name}-split.json"
        wall, _rc = _timed(
            [
                sys.executable,
                "-m",
                "vecu.tools.bench.replay_split",
                str(doc),
                "replay",
                *replay,
                "--out",
                str(out),
            ]
        )
        split = json.loads(doc.read_text())
        split["python_start"] = wall - split.pop("inner_s")
        split["wall_s"] = wall
        splits.append({k: round(v, 4) for k, v in split.items() if k != "exit"})
    med = statistics.median(walls)
    return {
        "log_s": round(log_s, 2),
        "exit": rc,
        "first_wall_s": round(warm, 3),  # the warm-up run (a compile if the cache was cold)
        "walls_s": [round(w, 3) for w in walls],
        "wall_median_s": round(med, 3),
        "realtime_factor_median": round(log_s / med, 1) if med else None,
        "realtime_factor_best": round(log_s / min(walls), 1) if walls else None,
        "split_median_s": {p: round(statistics.median(s[p] for s in splits), 4) for p in PARTS},
        "splits": splits,
        "command": plain[2:],
    }


def startup(a: argparse.Namespace) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        sub = a.subaru
        if sub is None:
            sub = d / "can_sample.log"
            with gzip.open(SUBARU / "can_sample.log.gz", "rb") as f:
                sub.write_bytes(f.read())
        own = a.own_log or _own_log(d)
        cases = {
            "subaru": [str(sub), "--dbc", str(a.subaru_dbc), "--mapping", "subaru_motec"],
            "own_60s": [str(own)],
        }
        doc = {name: _case(name, argv, d / name, a.repeat) for name, argv in cases.items()}
        helps = [_timed([sys.executable, "-m", "vecu.tools.cli", "replay", "--help"])[0]
                 for _ in range(a.repeat)]  # fmt: skip
    doc["help_wall_median_s"] = round(statistics.median(helps), 3)
    doc["host"] = {"cpus": os.cpu_count(), "load_avg_1min": round(os.getloadavg()[0], 2)}
    return doc


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("log", type=Path, nargs="?", help="a log to repeat (without --startup)")
    p.add_argument("--dbc")
    p.add_argument("--mapping")
    p.add_argument("--copies", type=int, default=40)
    p.add_argument("--startup", action="store_true", help="fresh processes, start-up included")
    p.add_argument("--subaru", type=Path, help="the Subaru log (default: the repository's)")
    p.add_argument("--subaru-dbc", type=Path, default=SUBARU / "sample_can_spec.dbc")
    p.add_argument("--own-log", type=Path, help="a 60 s log of our bus (default: made)")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)
    if not a.startup and a.log is None:
        p.error("give a LOG to repeat, or --startup")
    doc = startup(a) if a.startup else long_log(a)
    text = json.dumps(doc, indent=2)
    print(text)
    if a.out:
        a.out.write_text(text + "\n")
    return 0 if all(v.get("exit", 0) == 0 for v in doc.values() if isinstance(v, dict)) else 1


if __name__ == "__main__":
    sys.exit(main())
