"""``vecu identify``: calibrate the ekf estimator of a car from runs with truth, or from a drive
and a data sheet (``tools.identify.drive``)."""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from pathlib import Path

from vecu.tools.cli import argtypes
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input, check_output_file, read_text, write_text

NAME = "identify"
HELP = "calibrate the ekf estimator from runs with truth, or a car from a drive and a data sheet"


def _drive_help() -> str:
    from vecu.tools.identify.drive.command import HELP_TEXT

    return HELP_TEXT


DESCRIPTION = """\
Identify the [estimator] section of a vehicle parameter file (what the ekf observer mode
needs beyond the vehicle's geometry) from runs that carry the plant's ground truth:

  --vehicle N    simulate the declared training scenarios (tools/identify/sets.py:
                 calibration_drive, step_steer, accel_then_brake, ramp_steer,
                 hard_braking_stop) on the multi-body plant with CommonRoad vehicle N,
                 and the test scenarios for the test scores
  --log LOG ...  or read candump logs of our bus with the truth frames (vecu run writes
                 them in traffic.log); --test-log LOG ... for the test scores

Fitted: the roll, pitch and heave filters, the load model (11 coefficients per wheel, its
c0 the static loads), the tire model (bounded least squares), the brake balance and drive
split, the rolling resistance (f_rr R), the ABS age and whether the IMU reads gravity;
checked: the rolling radius and the mass, CG position and height the loads imply.
[estimator.noise] and [estimator.learning] are the tuned defaults, written out to be
edited. The [vehicle], [wheels], [tire] and [observer] sections of --base are kept (its
geometry, radii and v_min are used by the fits).

Output: -o OUT.toml (never the base or an existing file without --force; validated before
it is written, then written to a temporary file and renamed), OUT.identify.json beside it
(every fit, every score per set and per run) and, on stdout, the RMS error of every fitted
model part on the training and on the test set.

Examples:
  vecu identify --vehicle 1 -o cr_vehicle1_ekf.toml        # base: cr_vehicle1
  vecu identify --vehicle 2 --duration 4 --no-test -o quick.toml
  vecu identify --log runs/a/traffic.log runs/b/traffic.log --base cr_vehicle2 \\
                --test-log runs/c/traffic.log -o mine.toml
Needs scipy, an optional extra: pip install "vecu[fit]".

"""
DESCRIPTION += _drive_help()


def add_arguments(p: argparse.ArgumentParser) -> None:
    from vecu.tools.identify.drive import command as drive_cmd

    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--vehicle",
        type=int,
        metavar="N",
        help="CommonRoad vehicle 1, 2 or 3: simulate the declared scenarios",
    )
    src.add_argument(
        "--log",
        nargs="+",
        type=Path,
        metavar="LOG",
        help="candump logs of our bus with truth frames (training set)",
    )
    p.add_argument(
        "--test-log",
        nargs="+",
        type=Path,
        metavar="LOG",
        default=[],
        help="logs for the test scores (with --log; --vehicle simulates them)",
    )
    p.add_argument(
        "--base",
        metavar="NAME|FILE",
        help="vehicle file whose other sections are kept (default with --vehicle "
        "N: cr_vehicleN; required with --log)",
    )
    p.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        metavar="OUT.toml",
        help="parameter file to write (OUT.identify.json goes beside it)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite OUT (and its JSON) if it exists, even the base file",
    )
    p.add_argument(
        "--duration",
        type=argtypes.run_seconds,
        metavar="S",
        help="use only the first S seconds of every run (quick checks, tests)",
    )
    p.add_argument(
        "--no-test", action="store_true", help="with --vehicle: do not simulate the test scenarios"
    )
    p.add_argument(
        "--seed",
        type=argtypes.seed,
        default=0,
        metavar="N",
        help=f"sensor seed of the simulations, 0 .. {argtypes.SEED_MAX} (0)",
    )
    p.add_argument(
        "--sensors",
        default="realistic",
        metavar="realistic|ideal|FILE",
        help="sensor models of the simulations (default realistic)",
    )
    drive_cmd.add_arguments(p, src)


def _progress(text: str) -> None:
    """A progress line on a terminal's stderr (never in a pipe, a log or a test's capture)."""
    if sys.stderr.isatty():
        print(text, file=sys.stderr, flush=True)


def _command_line(args: argparse.Namespace) -> str:
    words = ["vecu identify"]
    if args.vehicle is not None:
        words.append(f"--vehicle {args.vehicle}")
    else:
        words.append("--log " + " ".join(str(p) for p in args.log))
    if args.duration is not None:
        words.append(f"--duration {args.duration:g}")
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    from vecu.tools.identify.drive import command as drive_cmd

    if args.sheet_template:
        return drive_cmd.run_template(args)
    if args.drive is not None:
        return drive_cmd.run_drive(args)
    for opt in ("sheet", "dbc", "mapping"):
        if getattr(args, opt) is not None:
            raise UserError(f"--{opt} goes with --drive (calibration from a drive)")
    from vecu.tools.identify import require_scipy

    require_scipy()  # before any simulation: one sentence naming the extra
    from vecu.plant.scenarios import VEHICLES

    if args.vehicle is not None and args.vehicle not in VEHICLES:
        known = ", ".join(map(str, VEHICLES))
        raise UserError(
            f"--vehicle: unknown vehicle {args.vehicle}; the CommonRoad sets are {known}"
        )
    if args.log is not None and args.base is None:
        raise UserError("--log needs --base NAME|FILE (the vehicle file to add [estimator] to)")
    if args.vehicle is not None and args.test_log:
        raise UserError("--test-log goes with --log; --vehicle simulates the test scenarios")

    from vecu.ecu.observer import load_params
    from vecu.tools.identify import report, sets, write
    from vecu.tools.identify.pipeline import identify
    from vecu.tools.identify.section import estimator_section, section_text

    base_name = args.base or f"cr_vehicle{args.vehicle}"
    base_file = write.base_path(base_name)
    if args.base is not None and base_file.exists():
        check_input(base_file, "--base")  # a binary or non-UTF-8 file: one sentence
    base = load_params(base_name)  # ConfigError: one sentence, exit 2
    write.check_targets(args.out, base_file, args.force)
    inputs = [(base_file, "--base"), *((p, "--log") for p in args.log or [])]
    for target in (args.out, write.json_path(args.out)):
        check_output_file(target, "-o", [] if args.force else inputs)
    train, test = _tables(args, base_file, sets)
    _progress("fitting ...")
    ident = identify(train, test, base)
    cmd = _command_line(args)
    where = (
        f"multi-body plant, vehicle {args.vehicle}, {args.sensors} sensors, seed {args.seed}"
        if args.vehicle is not None
        else "logs"
    )
    source = f"{cmd} (training: {', '.join(ident.train_names)}; {where})"
    tr, te = ident.scores["train"], ident.scores["test"]

    def pair(key: str, scale: float = 1.0, fmt: str = "{:.1f}") -> str:
        return " / ".join(report._cell(s[key], scale, fmt) for s in (tr, te))

    st = ident.static
    header = textwrap.wrap(
        f"Written by `{cmd}` (tools/identify): fitted on the training runs "
        f"{', '.join(ident.train_names)} ({where}). Fit RMS error, training / test "
        f"({', '.join(ident.test_names) or 'no test set'}): Fz {pair('fz_rms')} N, "
        f"Fx {pair('fx_rms')} N, Fy {pair('fy_rms')} N, roll {pair('roll_rms', 1e3, '{:.2f}')} "
        f"mrad, pitch {pair('pitch_rms', 1e3, '{:.2f}')} mrad. Implied (not read by the "
        f"estimator): CG height {st.cg_height:.3f} m, lateral transfer height "
        f"{st.load_height:.3f} m, front roll share {st.roll_share_front:.3f}. Every fit and "
        "score: the JSON vecu identify writes beside its output.",
        width=96,
    )
    text = write.compose(
        read_text(base_file, "--base"),
        section_text(ident, source, header),
        str(args.out),
    )
    section, _ = estimator_section(ident, source)
    meta = {
        "command": cmd,
        "base": str(base_file),
        "vehicle": args.vehicle,
        "logs": [str(p) for p in args.log or []],
        "test_logs": [str(p) for p in args.test_log],
        "duration": args.duration,
    }
    doc = report.to_json(ident, meta, section)
    write_text(args.out, text)
    write_text(write.json_path(args.out), json.dumps(doc, indent=1) + "\n")
    print(f"vecu identify: {cmd}")
    print("\n".join(report.fit_table(ident)))
    print()
    print("\n".join(report.summary_lines(ident, base)))
    print(f"wrote {args.out}, {write.json_path(args.out)}")
    return 0


def _tables(args: argparse.Namespace, base_file: Path, sets) -> tuple[list, list]:
    """(training tables, test tables) from the simulations or the logs."""
    if args.vehicle is not None:
        from vecu.tools.identify.simulate import simulate

        names = list(sets.TRAINING) + ([] if args.no_test else list(sets.TEST))
        tables = []
        for name in names:
            _progress(f"simulating {name} on vehicle {args.vehicle} ...")
            tables.append(
                simulate(
                    name,
                    args.vehicle,
                    params=base_file,
                    duration=args.duration,
                    seed=args.seed,
                    sensors=args.sensors,
                )
            )
        n = len(sets.TRAINING)
        return tables[:n], tables[n:]
    from vecu.tools.identify.logsource import read_log_table

    train = [read_log_table(p, args.duration).cut(args.duration) for p in args.log]
    test = [read_log_table(p, args.duration).cut(args.duration) for p in args.test_log]
    return train, test
