"""``vecu report RUN``: the paper's figures and a metrics page for a run."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "report"
HELP = "the paper's figures (PNG) and a metrics page (Markdown, HTML) for a run or a replay"
DESCRIPTION = """\
From a `vecu run` folder (estimates.csv + traffic.log) or a log of our bus with truth
frames, draw for Vx, Vy, yaw angle, sideslip, Fx, Fy, Fz and T (FL and RR wheels) the
reference (plant truth), the paper's open-loop model BO (recomputed from the run: driven by
the true torques and the measured steering) and the observer UIO, with the errors below;
and write report.md / report.html with the metrics table beside the paper's figures
(SPEC section 5). `vecu run` calls it at the end unless given --no-report. The old report
in the folder is replaced only once the new one is complete; the folder is locked meanwhile.
The run is read once, in blocks of 41 s: memory does not grow with its length. A run of up
to 4096 cycles (41 s) is drawn sample by sample; a longer one as the minimum and maximum of
each of at most 4096 equal stretches (the page says so); the metrics use every cycle.

From a `vecu replay` folder (estimates.csv, summary.json, ecu.log): figures of the
estimates, the mapping's references, the input frames (if replayed with --with-inputs) and
the quality of each estimate over time, a page with the inputs seen and the share of cycles
each estimate was VALID / DEGRADED / INVALID, and report.json; no truth comparison (a replay
folder has no ground truth; an own log's truth score from summary.json is shown as it is).
Read the same way, once, in blocks (memory does not grow with the replay's length): up to
4096 cycles drawn sample by sample, a longer replay as the minimum and maximum of each of
at most 4096 equal stretches, its quality as each stretch's worst code; the shares count
every cycle.

Examples:
  vecu report runs/paper_braking_in_turn-mb-seed0
  vecu report traffic.log --out /tmp/report
  vecu report runs/replay-can_sample
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "run", type=Path, metavar="RUN", help="run or replay folder, or log with truth frames"
    )
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder (default RUN/report)")
    p.add_argument("--params", metavar="NAME|FILE", help="vehicle parameters of the BO model")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr")


def _check_run(run: Path) -> None:
    """The run folder's files (or the log) readable text, summary.json a JSON object: one
    sentence naming the file otherwise (a missing file is load_run's sentence)."""
    from vecu.tools.cli.errors import UserError
    from vecu.tools.cli.fileio import check_input, read_text

    if not run.is_dir():
        check_input(run, "RUN", text=run.suffix.lower() in (".log", ".asc", ".csv", ".trc"))
        return
    for name in ("estimates.csv", "traffic.log"):
        if (run / name).exists():
            check_input(run / name, "RUN")
    summary = run / "summary.json"
    if summary.exists():
        try:
            doc = json.loads(read_text(summary, "RUN"))
        except json.JSONDecodeError as exc:
            raise UserError(
                f"RUN: {str(summary)!r} is not JSON ({exc.msg}, line {exc.lineno})"
            ) from None
        if not isinstance(doc, dict):
            raise UserError(f"RUN: {str(summary)!r} is not a vecu run summary (a JSON object)")


def _warn_truncated(run: Path) -> None:
    """A warning when the log read (RUN, or a run folder's traffic.log) was cut short."""
    import sys

    from vecu.tools.inspect.logcheck import truncation

    log = run / "traffic.log" if run.is_dir() else run
    why = truncation(log) if log.is_file() else None
    if why:
        print(f"vecu report: warning: the log {log} is truncated ({why}); the report covers "
              "the frames before the cut", file=sys.stderr)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from vecu.tools.cli.fileio import spec_file
    from vecu.tools.report.build import build_report  # matplotlib only when asked for

    _check_run(args.run)
    spec_file(args.params, "--params")
    rep = build_report(args.run, args.out, args.params, progress=not args.no_progress)
    _warn_truncated(args.run)  # after the report: a refused one is one sentence
    figs = rep.out_dir / "figures"
    print(f"wrote {len(rep.figures)} figures into {figs}, {rep.markdown}, {rep.html}")
    return 0
