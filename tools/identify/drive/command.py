"""``vecu identify --drive`` and ``--sheet-template``: the command side of the drive calibration.

``run_template(args)`` writes the commented data sheet (never over an existing file);
``run_drive(args)`` reads the sheet and the drive logs (ours, or another car's through
``--dbc`` and ``--mapping``), calibrates, checks the drive against the sheet and writes
OUT.toml and OUT.identify.json. Exit status: 0 done; 1 the drive contradicts the sheet (each
mismatch on stderr; ``--accept-mismatch`` writes the file anyway and exits 0 with the
warnings); 2 a user's mistake.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_output_file, write_text

HELP_TEXT = """\
Calibration from a drive without truth (a real car):

  vecu identify --sheet-template -o sheet.toml     a data sheet to fill (papers, weighbridge)
  vecu identify --drive LOG [LOG ...] --sheet sheet.toml -o car.toml
                 [--dbc CAR.dbc --mapping MAP.toml]   (another car's log: its DBC and mapping)
                 [--accept-mismatch]

From the drive's sensors alone (wheel speeds, IMU, steering; truth frames in a log of our
bus are never read): relative rolling radii (absolute against the sheet's speed_reference if
mapped, else the sheet's tire size), the gyro and ay offsets, whether the IMU reads gravity,
the roll and pitch gradients, the ABS frames' age, the cornering stiffness (yaw response),
the slip stiffness and the brake balance (axle slips), the longitudinal tire curve and its
friction peak (a firm braking's slips). From the sheet and stated priors: the geometry, the
load model (M h / L, M h / track, front roll-stiffness share 0.55), the lateral tire shape
and friction peak. Every key of car.toml says drive / sheet / prior with its 1-sigma
uncertainty and what the drive lacked; car.identify.json holds the same. A drive that
contradicts the sheet (track, radius, stiffness per load outside the passenger-tire range,
an implausible CG height) exits 1 unless --accept-mismatch. The mass and the CG height are
not observable from these sensors: get them right on the sheet.

The calibration drive (the plant's `calibration_drive` and `hard_braking_stop` scenarios,
14 s and 6.5 s, are the minimum):
  1. 10 s straight at a steady 50-100 km/h (radii, offsets; standstill 5 s first is better);
  2. two firm brake pulses, 0.15-0.3 g, straight (brake balance, slip stiffness, pitch);
  3. two throttle pulses from 60 km/h, 0.15-0.2 g (slip stiffness, ABS age, pitch);
  4. steering sweeps left and right at 60-80 km/h to 0.4-0.7 g, or a 0.4 g circle both
     ways (cornering stiffness, roll); one throttle and one brake pulse in the bend;
  5. one firm straight braking, 0.8 g from 100 km/h, then throttle (the tire's curve to
     its knee, which hard braking needs; the plant's `hard_braking_stop` scenario); a second
     log is fine: give both to --drive.
  A longer drive (2-5 minutes of the same) narrows every uncertainty. Drive on a dry, flat
  road (a grade reads as an ax offset).
At most 10 minutes of each log are read (or --duration): a longer log is cut with a
warning saying where. A log of our bus must be one continuous recording (a gap over 3 s,
time going back or a timestamp that is not a time is one sentence naming the frame);
another car's log is split at such breaks as vecu replay splits it.
"""


def add_arguments(p: argparse.ArgumentParser, src) -> None:
    """The drive options (``src``: the identify command's mutually exclusive source group)."""
    src.add_argument(
        "--drive",
        nargs="+",
        type=Path,
        metavar="LOG",
        help="calibrate from drive logs without truth (needs --sheet)",
    )
    src.add_argument(
        "--sheet-template",
        action="store_true",
        help="write a commented vehicle data sheet to -o and stop",
    )
    p.add_argument(
        "--sheet", type=Path, metavar="SHEET.toml", help="the vehicle data sheet (with --drive)"
    )
    p.add_argument("--dbc", type=Path, metavar="FILE", help="with --drive: another car's DBC")
    p.add_argument(
        "--mapping",
        metavar="NAME|FILE",
        help="with --drive: the mapping of that car's signals (vecu mapping)",
    )
    p.add_argument(
        "--accept-mismatch",
        action="store_true",
        help="write the file and exit 0 although the drive contradicts the sheet",
    )


def run_template(args: argparse.Namespace) -> int:
    from vecu.tools.identify.drive.sheet import TEMPLATE

    check_output_file(args.out, "-o", new=not args.force)  # never over a file unless --force
    write_text(args.out, TEMPLATE)
    print(
        f"wrote {args.out}: fill it, then vecu identify --drive LOG --sheet {args.out} -o CAR.toml"
    )
    return 0


def _base_file(sheet, folder: Path) -> Path:
    """A vehicle file of the sheet alone (for a mapping's m/s wheel speeds: its radius)."""
    from vecu.tools.identify.drive import priors

    text = (
        f'name = "{sheet.name}"\n[vehicle]\nmass = {sheet.mass}\nizz = '
        f"{priors.yaw_inertia(sheet)}\nlf = {sheet.lf}\nlr = {sheet.lr}\n"
        f"half_track_front = {sheet.track_front / 2}\nhalf_track_rear = "
        f"{sheet.track_rear / 2}\ncg_height = {sheet.cg_height}\nsteering_ratio = "
        f"{sheet.steering_ratio}\n[wheels]\ninertia = {priors.wheel_inertia(sheet)}\n"
        f"rolling_radius = {sheet.rolling_radius}\n[tire]\nc1 = 1.2801\nc2 = 23.99\n"
        "c3 = 0.52\nsigma_x = 0.1\nsigma_y = 0.1\n[observer]\ntheta = 100.0\n"
    )
    path = folder / "sheet_vehicle.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _read_drives(args: argparse.Namespace, sheet) -> tuple[list, list[str]]:
    """The drives' tables and the warnings about the other car's DBC and mapping (said by
    the caller once the drives are read and calibrated: a refused one is one sentence)."""
    from vecu.tools.identify.drive.source import read_foreign_log, read_own_log
    from vecu.tools.inspect.logio import check_readable

    for p in args.drive:
        check_readable(p)
    if args.dbc is None and args.mapping is None:
        if sheet.speed_reference is not None:
            raise UserError(
                "the sheet's speed_reference names a mapping's [reference]; our "
                "bus has none: remove it, or give --dbc and --mapping"
            )
        return [read_own_log(p, args.duration).cut(args.duration) for p in args.drive], []
    from vecu.tools.mapping.setup import load_foreign

    with tempfile.TemporaryDirectory() as tmp:
        foreign = load_foreign(args.mapping, args.dbc, str(_base_file(sheet, Path(tmp))))
    ref, n = sheet.speed_reference, args.duration
    return [read_foreign_log(p, foreign, ref, n).cut(n) for p in args.drive], list(foreign.warnings)


def run_drive(args: argparse.Namespace) -> int:
    from vecu.tools.identify import require_scipy

    require_scipy()
    if args.sheet is None:
        raise UserError(
            "--drive needs --sheet SHEET.toml (vecu identify --sheet-template "
            "-o sheet.toml writes one to fill)"
        )
    if (args.dbc is None) != (args.mapping is None):
        raise UserError("--dbc and --mapping go together (another car's log)")
    from vecu.tools.identify.drive.calibrate import calibrate
    from vecu.tools.identify.drive.checks import mismatches
    from vecu.tools.identify.drive.output import summary_lines, to_json, vehicle_text
    from vecu.tools.identify.drive.sheet import load_sheet
    from vecu.tools.identify.write import check_targets, json_path

    sheet = load_sheet(args.sheet)
    check_targets(args.out, args.sheet, args.force)
    inputs = [(args.sheet, "--sheet"), *((p, "--drive") for p in args.drive)]
    if args.dbc is not None:
        inputs.append((args.dbc, "--dbc"))
    for target in (args.out, json_path(args.out)):
        check_output_file(target, "-o", inputs)
    drives, warned = _read_drives(args, sheet)
    cal = calibrate(drives, sheet)
    found = mismatches(cal, drives)
    for w in warned:
        print(f"warning: {w}", file=sys.stderr)
    cmd = "vecu identify --drive " + " ".join(str(p) for p in args.drive) + f" --sheet {args.sheet}"
    meta = {
        "command": cmd,
        "sheet": str(args.sheet),
        "logs": [str(p) for p in args.drive],
        "dbc": None if args.dbc is None else str(args.dbc),
        "mapping": args.mapping,
        "accepted_mismatch": bool(found and args.accept_mismatch),
    }
    for m in found:
        print(f"MISMATCH {m.what}: {m.text}", file=sys.stderr)
    if found and not args.accept_mismatch:
        print(
            f"vecu identify: the drive contradicts the sheet in {len(found)} point(s); "
            "nothing written: correct the sheet, or add --accept-mismatch",
            file=sys.stderr,
        )
        return 1
    text = vehicle_text(cal, cmd, found)  # (after the mismatches: a value out of range is one)
    write_text(args.out, text)
    write_text(json_path(args.out), json.dumps(to_json(cal, meta, found), indent=1) + "\n")
    print(f"vecu identify: {cmd}")
    print("\n".join(summary_lines(cal)))
    print(f"wrote {args.out}, {json_path(args.out)}")
    return 0
