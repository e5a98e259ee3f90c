"""``vecu hil-check``: the plant as the test bench against an ECU under test on a bus."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

from vecu.plant import scenarios
from vecu.tools.cli.argtypes import nonnegative_seconds, positive_seconds
from vecu.tools.cli.busopts import HELP_EPILOG, add_bus_arguments, describe_bus, open_bus
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input, check_output_file, same_file
from vecu.tools.cli.plantopts import add_plant_arguments
from vecu.tools.cli.progress import Progress, compile_notice, plant_kernels

log = logging.getLogger(__name__)

NAME = "hil-check"
HELP = "check an ECU on a bus against its contract (the plant as the test bench)"
DESCRIPTION = f"""\
Play scenarios in real time from the plant to the ECU under test (ours, `vecu ecu`, or
any ECU that implements vecu_inputs.dbc / vecu_outputs.dbc) and check its contract:
  cycle_time.MSG         every output message at its DBC cycle time (period, jitter, gaps)
  e2e_crc.MSG, e2e_counter.MSG   CRC and counter sequence of every output frame
  response_latency, processing_latency   IMU fault probes swept across the ECU's cycle
  timeout_reaction.MSG, recovery.MSG   wheel-speed frames stopped for --gap s at --gap-at s:
                         dependent estimates invalid in time, valid again in time
  timeout_independent.MSG   estimates that do not need the wheel speeds (FZ) stay valid
  values.NAME            estimates against the plant's truth within the tolerances
Limits: --tolerances FILE (TOML; keys you omit keep the shipped default, see
tools/hil/tolerances/default.toml). Writes JUnit XML (--junit) and JSON (--json), checked
before the first scenario and written whole at the end; the exit status is 0 when every
check passes, 1 when any fails, 2 for a usage error. Progress on stderr (--no-progress: none).

examples:
  vecu hil-check --interface socketcan --channel can0 --junit hil.xml --json hil.json
  vecu hil-check --interface udp_multicast --channel 239.74.163.2 --model twotrack \\
      --duration 6 --gap-at 2.5

{HELP_EPILOG}"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plant_arguments(p, repeat_scenario=True)
    p.add_argument(
        "--duration",
        type=positive_seconds,
        metavar="S",
        help="seconds of each scenario to play (default: all of it)",
    )
    p.add_argument(
        "--gap-at",
        type=nonnegative_seconds,
        metavar="S",
        help="when the wheel-speed frames stop (default: 3 s before the end, at least 1.5 s; "
        "the scenario is scored before and after)",
    )
    p.add_argument(
        "--gap",
        type=positive_seconds,
        default=0.5,
        metavar="S",
        help="how long they stay off (default 0.5 s)",
    )
    p.add_argument("--tolerances", type=Path, metavar="FILE", help="contract limits (TOML)")
    p.add_argument(
        "--wait",
        type=positive_seconds,
        default=10.0,
        metavar="S",
        help="wait this long for the ECU's first status frame (default 10 s)",
    )
    p.add_argument("--junit", type=Path, metavar="FILE", help="write a JUnit XML report")
    p.add_argument("--json", type=Path, metavar="FILE", help="write a JSON report")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr")
    add_bus_arguments(p)


def _check_files(args: argparse.Namespace) -> None:
    """Inputs readable, outputs writable and distinct, before the bench starts."""
    inputs = []
    if args.tolerances is not None:
        inputs.append((check_input(args.tolerances, "--tolerances"), "--tolerances"))
    for s in args.scenario or []:
        if s.endswith(".toml") or "/" in s:
            inputs.append((check_input(s, "--scenario"), "--scenario"))
    if args.sensors.endswith(".toml") or Path(args.sensors).is_file():
        inputs.append((check_input(args.sensors, "--sensors"), "--sensors"))
    if args.junit and args.json and same_file(args.junit, args.json):
        raise UserError(f"--junit and --json name the same file {str(args.json)!r}; give two")
    for opt in ("junit", "json"):
        if getattr(args, opt):
            check_output_file(getattr(args, opt), f"--{opt}", inputs)


def _check_args(args: argparse.Namespace) -> None:
    _check_files(args)
    gap_end = None if args.gap_at is None else args.gap_at + args.gap
    if args.duration is not None and gap_end is not None and gap_end >= args.duration:
        raise UserError(
            f"the wheel-speed gap ({args.gap_at} + {args.gap} s) must end before --duration "
            f"{args.duration} s"
        )


def _play(rig, stop, name: str, quiet: bool):
    """Play one scenario; its progress is wall time over its duration (it runs in real time),
    updated from the ``should_stop`` the rig's loop asks every period."""
    with Progress(f"vecu hil-check {name}", rig.duration_s, "s", enabled=not quiet) as bar:
        t0 = time.monotonic()

        def should_stop() -> bool:
            bar.update_to(time.monotonic() - t0)
            return stop()

        return rig.run(should_stop)


def run(args: argparse.Namespace) -> int:
    from vecu.tools.cli.shutdown import StopFlag
    from vecu.tools.hil import report, tolerances
    from vecu.tools.hil.checks import run_checks
    from vecu.tools.hil.rig import HilRig
    from vecu.tools.rig.rtsetup import realtime

    _check_args(args)
    tol = tolerances.load(args.tolerances)
    names = args.scenario or [scenarios.DEFAULT]
    bus = open_bus(args)
    where = describe_bus(bus, args)
    if not args.no_progress:
        compile_notice("vecu hil-check", plant_kernels(args.model))
    sessions = []
    wall0 = time.perf_counter()
    try:
        rigs = [
            HilRig(
                bus, s, args.model, args.seed, args.sensors, args.duration, args.gap_at, args.gap
            )
            for s in names
        ]
        with realtime(), StopFlag() as stop:  # the set-up released on any way out
            for name, rig in zip(names, rigs, strict=True):
                print(
                    f"vecu hil-check: {name} ({rig.duration_s:.1f} s) on {where}", file=sys.stderr
                )
                t0 = time.perf_counter()
                ready = rig.wait_for_ecu(args.wait)
                rec = _play(rig, stop, name, args.no_progress) if ready else rig.rec
                results = run_checks(rec, rig.outputs, tol)
                sessions.append(
                    (
                        name,
                        results,
                        time.perf_counter() - t0,
                        rig.timeline.as_dict(),
                        {
                            "late": rec.late_periods,
                            "skipped": rec.skipped_periods,
                            "bus_timestamps": rec.bus_timestamps,
                        },
                    )
                )
                if stop():
                    break
    finally:
        bus.shutdown()
    settings = {
        "model": args.model,
        "seed": args.seed,
        "sensors": args.sensors,
        "duration_s": args.duration,
        "gap_at_s": args.gap_at,
        "gap_s": args.gap,
        "tolerances": tol.as_dict(),
        "wall_s": time.perf_counter() - wall0,
    }
    failed = 0
    for name, results, _, _, bench in sessions:
        print(
            f"== {name} (bench periods > 1 ms late: {bench['late']}, skipped: {bench['skipped']})"
        )
        print(report.table(results))
        failed += sum(not r.passed for r in results)
    if args.junit:
        report.write_junit(args.junit, sessions, settings)
    if args.json:
        report.write_json(args.json, sessions, settings)
    total = sum(len(s[1]) for s in sessions)
    print(
        f"vecu hil-check: {total - failed} of {total} checks passed"
        + (f"; FAILED: {failed}" if failed else "")
    )
    log.debug("settings: %s", json.dumps(settings, default=str))
    return 1 if failed else 0
