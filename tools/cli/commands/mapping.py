"""``vecu mapping check|suggest``: check another car's mapping on a log, or draft one."""

from __future__ import annotations

import argparse
from pathlib import Path

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_output_file, read_text, write_text

NAME = "mapping"
HELP = "check another car's mapping against its log (signs, scales), or draft one from its DBC"
INTRO = """\
Before `vecu replay` runs the observer on another car's log, its mapping (which DBC signal
feeds each observer input, with unit, scale, offset, sign) must be right. Two helpers:

"""
CHECK = """\
  vecu mapping check LOG --dbc DBC --mapping FILE
      per input: frames seen, rate, range; then the checks a vehicle engineer does by
      hand, while the car moves: wheel speeds against each other (one wheel off by a
      factor), yaw rate against the rear wheel-speed difference over the track, ay against
      yaw rate x speed, ax against the derivative of the mean wheel speed, steering against
      yaw rate / speed, each speed reference against the wheel speeds. Prints each sign
      or scale it believes wrong and the mapping line to change. A check the log cannot
      decide (judged on the correlation's significance and on the motion against the
      signal's own noise, not on a fixed amplitude) says "not checked" and what to drive.
      Exit 0: "all checks pass", every check ran and passed; 1: a check failed; 3: none
      failed but some are not checked ("N checks pass, M not checked (...)": the mapping
      is not confirmed yet, drive more); 2: a bad file or option.

"""
SUGGEST = """\
  vecu mapping suggest --dbc DBC [--out FILE [--force]]
      drafts a mapping from the DBC's signal names and units (wheel speeds, yaw rate,
      lateral/longitudinal acceleration, steering angle) for you to confirm; signs cannot
      be read from names: run `check` on it. With --out it also writes the car's data sheet
      to fill beside it (FILE's stem + .sheet.toml), for `vecu identify --drive`, which
      writes the car's vehicle file: the draft points at no other car's calibration. An
      existing FILE (or sheet) is never replaced (it may be yours) unless --force is given.

"""
EXAMPLES = """\
Examples:
  vecu mapping suggest --dbc mycar.dbc --out mycar.toml
  vecu mapping check drive.log --dbc mycar.dbc --mapping mycar.toml
"""
DESCRIPTION = INTRO + CHECK + SUGGEST + EXAMPLES


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    fmt = argparse.RawDescriptionHelpFormatter
    c = sub.add_parser("check", help="check a mapping's signs and scales on a log",
                       description=INTRO + CHECK, formatter_class=fmt)  # fmt: skip
    c.add_argument("log", type=Path, metavar="LOG", help="a log of the car driving")
    c.add_argument("--dbc", type=Path, required=True, metavar="FILE", help="the car's DBC")
    c.add_argument("--mapping", required=True, metavar="NAME|FILE", help="the mapping to check")
    c.add_argument("--params", metavar="NAME|FILE", help="parameter set (overrides the mapping's)")
    s = sub.add_parser("suggest", help="draft a mapping from a DBC's names and units",
                       description=INTRO + SUGGEST, formatter_class=fmt)  # fmt: skip
    s.add_argument("--dbc", type=Path, required=True, metavar="FILE", help="the car's DBC")
    s.add_argument("--out", type=Path, metavar="FILE", help="write the draft here (else stdout)")
    s.add_argument("--force", action="store_true", help="replace --out FILE if it exists")


def run(args: argparse.Namespace) -> int:
    if args.action == "check":
        return _check(args)
    if args.action == "suggest":
        return _suggest(args)
    raise UserError("give an action: vecu mapping check ... or vecu mapping suggest ...")


def _suggest(args) -> int:
    from vecu.tools.identify.drive.sheet import TEMPLATE
    from vecu.tools.mapping.dbcload import load_foreign_dbc
    from vecu.tools.mapping.suggest import draft, sheet_path, suggest

    sheet = None
    if args.out is not None:  # before the work: never over the DBC or an existing mapping
        sheet = sheet_path(args.out)
        for target in (args.out, sheet):
            check_output_file(target, "--out", [(args.dbc, "--dbc")], new=not args.force)
    db = load_foreign_dbc(args.dbc)
    text = draft(suggest(db), args.dbc.name, sheet.name if sheet else "SHEET.toml")
    if args.out is None or sheet is None:
        print(text, end="")
        return 0
    write_text(args.out, text)
    write_text(sheet, TEMPLATE)
    print(f"wrote {args.out}: confirm each line, then run vecu mapping check on a log")
    print(f"wrote {sheet}: fill it from the car's papers, then vecu identify --drive LOG "
          f"--sheet {sheet} --dbc {args.dbc} --mapping {args.out} -o CAR.toml")  # fmt: skip
    return 0


def _check(args) -> int:
    import numpy as np

    from vecu import dbc as ours
    from vecu.ecu.com.codec import Codec
    from vecu.ecu.runtime.iomap import REQUIRED_INPUTS
    from vecu.tools.inspect.logio import check_readable, read_log
    from vecu.tools.mapping.check import V_MOVING, check, speed_references
    from vecu.tools.mapping.series import input_series
    from vecu.tools.mapping.setup import load_foreign

    check_readable(args.log)
    foreign = load_foreign(args.mapping, args.dbc, args.params)
    m = foreign.mapping
    inputs = Codec.from_dbc(ours.path(ours.INPUTS), required=REQUIRED_INPUTS)
    series = input_series(read_log(args.log), m, foreign.db, inputs)
    if series.frames_read == 0:
        raise UserError(f"the log {args.log} holds no CAN frames")
    for w in foreign.warnings:
        print(f"warning: {w}")
    dur = float(series.t[np.isfinite(series.t)][-1]) if series.t.size else 0.0
    print(f"vecu mapping check: {args.log} with {m.path.name} ({series.frames_read} frames, "
          f"{dur:.1f} s)")  # fmt: skip
    print(f"{'input':10s} {'message':28s} {'frames':>7s} {'rate Hz':>8s}  range")
    for name, src in m.inputs.items():
        st = next(s for s in series.streams
                  if (s.frame_id, s.channel) == (src.frame_id, src.channel))  # fmt: skip
        span = st.last_t - st.first_t if st.frames > 1 else 0.0
        rate = (st.frames - 1) / span if span > 0 else 0.0
        x = series.values[name]
        x = x[np.isfinite(x)]
        rng = f"{x.min():.4g} .. {x.max():.4g} {src.si_unit}" if x.size else "never seen"
        print(f"{name:10s} {st.label[:28]:28s} {st.frames:7d} {rate:8.1f}  {rng}")
    lines = read_text(m.path, "--mapping").splitlines()
    findings = check(series, m)
    print(f"checks (while moving above {V_MOVING:g} m/s):")
    wrong: list[str] = []
    for name, src in m.inputs.items():
        if not np.isfinite(series.values[name]).any():
            wrong.append(name)
            print(f"  WRONG {name}: never seen in the log ({src.message}, 0x{src.frame_id:X})")
    for f in findings:
        tag = {True: "ok   ", False: "WRONG", None: "-    "}[f.ok]
        label = f.input if f.table == "inputs" else f"reference.{f.input}"
        print(f"  {tag} {label}: {'not checked: ' if f.ok is None else ''}{f.text}")
        if f.ok is False:
            wrong.append(label)
            src = (m.inputs if f.table == "inputs" else m.reference).get(f.input)
            if src is not None and src.line:
                fix = f.fix.replace("flip sign", f"set sign = {-src.sign:g}")
                print(f"        change {m.path.name}:{src.line}: {lines[src.line - 1].strip()}")
                print(f"        -> {fix}")
    others = [n for n in m.reference if n not in speed_references(m)]
    if others:
        print(f"  (reference {', '.join(others)}: not a speed, nothing to check it against)")
    print(verdict(findings, wrong))
    return 1 if wrong else 3 if any(f.ok is None for f in findings) else 0


def verdict(findings, wrong: list[str]) -> str:
    """The last line: all pass only when every check ran and passed."""
    passed = sum(f.ok is True for f in findings)
    unchecked = [f for f in findings if f.ok is None]
    names = ", ".join(f.input if f.table == "inputs" else f"reference.{f.input}"
                      for f in unchecked)  # fmt: skip
    lacks = " and ".join(dict.fromkeys(f.lacks for f in unchecked if f.lacks))
    todo = f"{len(unchecked)} not checked ({names}): the log lacks {lacks}" if unchecked else ""
    if wrong:
        return (f"{len(wrong)} check(s) failed ({', '.join(wrong)}): fix the mapping lines "
                f"above{f'; {todo}' if todo else ''}")  # fmt: skip
    if unchecked:
        return f"{passed} checks pass, {todo}; drive what the lines above say and check again"
    return "all checks pass"
