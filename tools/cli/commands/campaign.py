"""``vecu campaign SPEC.toml`` and ``vecu campaign report DIR``: sweeps on dask.distributed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vecu.tools.cli import argtypes
from vecu.tools.cli.errors import UserError

NAME = "campaign"
HELP = "run a sweep or a fleet of logs on dask.distributed (Parquet results, resumable, report)"
EXTRA = 'pip install "vecu[campaign]"'
MAX_WORKERS = 256
MAX_WORST = 1000
MAX_RUNS = 100_000  # tools.campaign.spec.MAX_RUNS (not imported here: --help stays light)
DESCRIPTION = f"""\
Run every run a campaign spec describes (scenarios x vehicles x models x modes x sensor
presets x seeds x fault specs x Monte Carlo draws of the car, and/or every log of a
folder with one mapping) on Dask's distributed scheduler, one row per run in
DIR/results.parquet, written as runs finish. Each run is the same as `vecu run` with the
same options (lockstep, deterministic from its seed), on a copy-free in-process bus.

  vecu campaign SPEC.toml [--out DIR] [--workers N | --scheduler tcp://HOST:8786]
  vecu campaign report DIR [--out REPORT_DIR]

A campaign is resumable: started again on the same DIR it runs only what is missing (an
interrupted one, or a spec with more runs); a run is never counted twice; a worker that
dies has its runs done again elsewhere. The spec format is in tools/campaign/spec.py, an
example with every key in tools/campaign/examples/demo.toml. Monte Carlo spreads vary the
plant's car (mass, CG height, friction, tire stiffness) and the sensor offsets; the ECU
keeps its calibration. The report (DIR/report/index.html) shows each metric's distribution
per mode, scenario and vehicle, the worst runs with the `vecu run ...` line that redoes
each alone, and the medians against the paper's figures.

Examples:
  vecu campaign tools/campaign/examples/demo.toml              # local cluster, one worker a core
  vecu campaign demo.toml --workers 2 --out campaigns/demo
  dask scheduler --port 8786 & dask worker tcp://127.0.0.1:8786 --nworkers 2 &
  vecu campaign demo.toml --scheduler tcp://127.0.0.1:8786      # an existing cluster
  vecu campaign report campaigns/demo                           # campaigns/demo/report/

Needs the extra {EXTRA} (dask[distributed], pyarrow).
Before the first run every worker loads the numba kernels the runs need (or compiles them,
with a line every 10 s), so that the time the summary gives counts runs only; it gives the
kernels' time apart, e.g. "16 runs done in 3.6 s (+ 41 s compiling the kernels on 2
workers)" or "(kernels warm, loaded on 2 workers in 1.9 s)". `vecu warmup` on each host
compiles them ahead (a local cluster's are compiled once here and loaded by its workers).
A spec may describe at most {MAX_RUNS:,} runs (counted before any is built: more is refused
with the count; split it). SIGINT or SIGTERM stops it within a second or so: the finished
runs are kept (results.parquet is only ever replaced whole, never written empty), the others
cancelled; it says "interrupted" and a resumed campaign runs each missing run once.

Exit status: 0 every run has its row; 1 some runs failed (no row: they run again when the
campaign is resumed) or could not be done (their `error` column); 2 a usage error; 130 / 143
interrupted by SIGINT / SIGTERM.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.toml|report", help="the campaign spec, or `report`")
    p.add_argument("results", nargs="?", metavar="DIR", help="report: the campaign's folder")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="campaign: results folder (default campaigns/<spec name>); report: the "
        "report's folder (default DIR/report)",
    )
    p.add_argument("--workers", type=argtypes.int_range(1, MAX_WORKERS), metavar="N",
                   help=f"worker processes of the local cluster, 1 .. {MAX_WORKERS} (default "
                   "one per core)")  # fmt: skip
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="submit to this dask scheduler instead of starting a local cluster "
                   "(its workers need the same vecu installed)")  # fmt: skip
    p.add_argument("--worst", type=argtypes.int_range(1, MAX_WORST), default=10, metavar="N",
                   help=f"report: list the N worst runs of each headline metric, 1 .. "
                   f"{MAX_WORST} (10)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")


def require_campaign_extra() -> None:
    """A one-sentence UserError naming the extra when dask or pyarrow is missing."""
    try:
        import dask.distributed  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise UserError(f"vecu campaign needs {exc.name}, not installed: {EXTRA}") from None


def run(args: argparse.Namespace) -> int:
    require_campaign_extra()
    if args.spec == "report":
        return _report(args)
    if args.results is not None:
        raise UserError(f"unexpected argument {args.results!r}: give one SPEC.toml")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers is for the local cluster; not with --scheduler")
    if args.scheduler and "://" not in args.scheduler:
        raise UserError(f"--scheduler must be like tcp://HOST:8786, got {args.scheduler!r}")
    return _campaign(args)


def _campaign(args: argparse.Namespace) -> int:
    from vecu.tools.campaign.engine import Warm, close_client, execute, open_client
    from vecu.tools.campaign.spec import load_spec
    from vecu.tools.campaign.store import ResultStore
    from vecu.tools.cli.commands.warmup import warm_here
    from vecu.tools.cli.fileio import check_input
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.cli.progress import Progress
    from vecu.tools.cli.shutdown import StopFlag

    check_input(args.spec, "SPEC")
    spec = load_spec(args.spec)
    out = args.out or Path("campaigns") / spec.name
    with OutputDir(out, "--out", [(spec.path, "SPEC")]) as outdir:
        store = ResultStore(outdir.path)
        todo = sum(c.run_id not in store.done for c in spec.cells)
        print(f"vecu campaign: {spec.name}: {len(spec.cells)} runs, {len(spec.cells) - todo} "
              f"already done, {todo} to run -> {outdir.path / 'results.parquet'}")  # fmt: skip
        parts = kernel_parts(spec.cells)
        here_s = 0.0  # [s] compiling in this process, for a local cluster to load
        if todo and not args.scheduler:
            here_s = warm_here("vecu campaign", parts)
        if not todo:
            store.flush()
            print("vecu campaign: nothing to run; `vecu campaign report` shows the results")
            return 0
        with StopFlag() as stop:  # from the cluster's start: a signal is seen at once after it
            try:
                client = open_client(args.scheduler, args.workers)
            except OSError as exc:
                raise UserError(f"--scheduler {args.scheduler}: cannot connect ({exc})") from None
            bar = Progress("vecu campaign", todo, "runs", enabled=not args.no_progress,
                           stopped=stop)  # fmt: skip
            warm = Warm()
            try:
                # every worker loads (or compiles) the kernels before the clock starts
                warm = _warm_workers(client, parts, stop)
                with bar:
                    res = execute(client, spec.cells, store,
                                  progress=lambda n, _t, note: bar.update_to(n, note),
                                  should_stop=stop)  # fmt: skip
            finally:
                close_client(client, fast=stop())
    print(f"vecu campaign: {res.ran} runs done in {res.wall_s:.1f} s "
          f"({compile_note(here_s, warm)}), {res.skipped} skipped (already done), "
          f"{res.errors} could not run, {len(res.failed)} failed")  # fmt: skip
    if res.stopped:
        print(f"vecu campaign: interrupted by {stop.signal_name}: {res.ran} of {todo} runs "
              "kept; start it again to run what is missing")  # fmt: skip
        return stop.exit_status or 130
    if stop():
        # the signal came while the cluster closed, after the last run: every row is kept,
        # but the exit status still says the command was stopped (as any signalled command)
        print(f"vecu campaign: interrupted by {stop.signal_name} after the last run: all "
              f"{res.ran} runs kept")  # fmt: skip
        return stop.exit_status or 130
    if res.failed or res.errors:
        print(f"vecu campaign: {len(res.failed) + res.errors} runs without a result (see the "
              "error column; failed runs run again on resume)", file=sys.stderr)  # fmt: skip
        return 1
    return 0


def kernel_parts(cells) -> tuple[str, ...]:
    """The ``vecu warmup`` parts the campaign's runs use: a sweep's plant models (mb_cr, the
    CommonRoad package's own, needs only the ECU and sensors, which the two-track part
    has), a fleet's ECU and log decoder."""
    from vecu.tools.cli.commands.warmup import PARTS

    kinds = {c.kind for c in cells}
    need = {("mb" if c.model == "mb" else "twotrack") for c in cells if c.kind != "replay"}
    if "replay" in kinds:
        need |= {"twotrack", "decoder"}
    return tuple(p for p in PARTS if p in need)


def _warm_workers(client, parts, stop):
    """The workers' warm-up (``engine.warm_workers``), with the compile notice and a line
    every 10 s when some worker has no cached kernels (asked first: a look at its cache)."""
    from vecu.tools.campaign.engine import warm_workers, workers_cold
    from vecu.tools.cli.commands.warmup import compile_watch

    cold = workers_cold(client, parts)
    if not cold:
        return warm_workers(client, parts, should_stop=stop)
    with compile_watch("vecu campaign", f"on {_workers(cold)} before the first run") as watch:
        warm = warm_workers(client, parts, should_stop=stop)
        if warm.stopped:
            watch.stop()
    return warm


def _workers(n: int) -> str:
    return f"{n} worker{'s' if n != 1 else ''}"


def compile_note(here_s: float, warm) -> str:
    """What the summary says of the kernels, apart from the runs' time: compiled here (for
    a local cluster's workers to load), compiled or loaded on the workers before the clock."""
    if warm.stopped:
        return "stopped while the workers loaded their kernels"
    here = f"{here_s:.0f} s compiling the kernels here" if here_s else ""
    if not warm.workers:
        return f"+ {here}" if here else "no worker was there to warm before the first run"
    on = _workers(warm.workers)
    if warm.compiled:
        of = f"{warm.compiled} of {on}" if warm.compiled < warm.workers else on
        there = f"{warm.seconds:.0f} s compiling {'them' if here else 'the kernels'} on {of}"
        return f"+ {here}, {there}" if here else f"+ {there}"
    if here:
        return f"+ {here}, {warm.seconds:.1f} s loading them on {on}"
    return f"kernels warm, loaded on {on} in {warm.seconds:.1f} s"


def _report(args: argparse.Namespace) -> int:
    from vecu.tools.campaign.report import write_report

    if args.results is None:
        raise UserError("vecu campaign report needs the campaign's folder: report DIR")
    html = write_report(Path(args.results), args.out, worst=args.worst)
    print(f"vecu campaign report: {html}")
    return 0
