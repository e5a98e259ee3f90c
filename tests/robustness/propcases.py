"""What the property test of the command line (``test_property_cli.py``) feeds every subcommand:
the subcommands and their options as the CLI's own parser lists them, a cheap valid command
line for each, the sample file each file option reads, and the bad values and files drawn
for them (imported with ``sys.path``, like ``robust_helpers``).

A subcommand the parser lists and ``BASES`` lacks fails the test by its name; an option is
classified from its parser entry (``classify``): an input file (``type=Path`` or a metavar
naming a FILE, LOG, RUN, DIR or SPEC), an output (``OUTPUTS``), a number (an int or float
type) or free text, so a new option is covered without an entry here.
"""

from __future__ import annotations

import argparse
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

from vecu.tools.cli.entry import build_parser

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"

# a cheap command line per subcommand that runs (exit 0 or 1) with good inputs; {name} is a
# sample file (``SAMPLES``) copied into the example's folder, {out} that folder, {chan} a bus
# channel of the example's own
BASES: dict[str, list[str]] = {
    "warmup": ["warmup", "--check"],
    "run": ["run", "--duration", "0.02", "--no-report", "--no-progress", "--out", "{out}/run"],
    "plant": ["plant", "--lockstep", "--duration", "0.02"],
    "ecu": ["ecu", "--duration", "0.05", "--interface", "virtual", "--channel", "{chan}"],
    "dump": ["dump", "{ownlog}", "--no-progress"],
    "replay": ["replay", "{fixlog}", "--dbc", "{fixdbc}", "--mapping", "{fixmap}",
               "--out", "{out}/replay"],
    "mapping check": ["mapping", "check", "{fixlog}", "--dbc", "{fixdbc}", "--mapping",
                      "{fixmap}"],
    "mapping suggest": ["mapping", "suggest", "--dbc", "{fixdbc}", "--out", "{out}/m.toml"],
    "report": ["report", "{run}", "--out", "{out}/report", "--no-progress"],
    "bench": ["bench", "--quick", "--only", "codec", "--out", "{out}/b.json", "--no-progress"],
    "hil-check": ["hil-check", "--duration", "0.3", "--wait", "0.05", "--interface",
                  "virtual", "--channel", "{chan}", "--no-progress"],
    "tirefit": ["tirefit", "--commonroad-vehicle", "2", "--points", "5"],
    "identify": ["identify", "--vehicle", "2", "--duration", "0.5", "--no-test",
                 "-o", "{out}/id.toml"],
    "fmu build": ["fmu", "build", "-o", "{out}/e.fmu"],
    "fmu doc": ["fmu", "doc", "{fmu}", "-o", "{out}/fmu.md"],
    "campaign": ["campaign", "{spec}", "--out", "{out}/camp", "--no-progress"],
    "dbc-doc": ["dbc-doc", "--stdout"],
}  # fmt: skip
# options that need another command line than their subcommand's (exclusive groups, modes)
CONTEXTS: dict[tuple[str, str], list[str]] = {
    ("tirefit", "--csv"): ["tirefit", "--csv", "{csv}"],
    ("identify", "--log"): ["identify", "--log", "{runlog}", "--base", "cr_vehicle2",
                            "-o", "{out}/id.toml"],
    ("identify", "--test-log"): ["identify", "--log", "{runlog}", "--base", "cr_vehicle2",
                                 "-o", "{out}/id.toml"],
    **{("identify", o): ["identify", "--drive", "{fixlog}", "--sheet", "{sheet}", "--dbc",
                         "{fixdbc}", "--mapping", "{fixmap}", "-o", "{out}/id.toml"]
       for o in ("--drive", "--sheet", "--dbc", "--mapping")},
    ("campaign", "results"): ["campaign", "report", "{campdir}"],
    ("campaign", "--worst"): ["campaign", "report", "{campdir}"],
    ("dump", "--bus-config"): ["dump", "--duration", "0.05"],
    ("dump", "--interface"): ["dump", "--duration", "0.05"],
    ("dump", "--channel"): ["dump", "--duration", "0.05", "--interface", "virtual"],
    ("dump", "--bitrate"): ["dump", "--duration", "0.05"],
    ("dump", "--bus-opt"): ["dump", "--duration", "0.05"],
}  # fmt: skip
# where the real work begins after every input was read and checked: the test stops there
# (a simulation of minutes, a dask cluster) and counts the inputs as accepted
WORK: dict[str, tuple[str, ...]] = {
    "identify": (
        "vecu.tools.identify.simulate._Recorder.run",
        "vecu.tools.identify.pipeline.identify",
        "vecu.tools.identify.drive.calibrate.calibrate",
    ),
    "campaign": ("vecu.tools.campaign.engine.open_client",),
    "report": ("vecu.tools.report.build.make_figures", "vecu.tools.report.build.replay_figures"),
}
# options that write (a file, or a folder: metavar DIR)
OUTPUTS = {
    "run": {"--out"}, "ecu": {"--summary-json"}, "dump": {"--log"}, "replay": {"--out", "--log"},
    "mapping suggest": {"--out"}, "report": {"--out"}, "bench": {"--out"},
    "hil-check": {"--junit", "--json"}, "identify": {"-o"}, "fmu build": {"-o"},
    "fmu doc": {"-o"}, "campaign": {"--out"},
}  # fmt: skip
# the file an input option reads (sample names below); unlisted: a generic text file
READS = {
    "--params": "params", "--base": "params", "--scenario": "scenario", "--sensors": "sensors",
    "--faults": "faults", "--mapping": "fixmap", "--bus-config": "ini", "--tolerances": "tol",
    "--compare": "benchjson", "--csv": "csv", "--sheet": "sheet", "--log": "runlog",
    "--test-log": "runlog", "--drive": "fixlog", "spec": "spec", "fmu": "fmu", "run": "run",
    "results": "campdir",
}  # fmt: skip
READS_IN = {
    ("dump", "source"): "ownlog", ("dump", "--dbc"): "owndbc", ("dbc-doc", "dbc"): "owndbc",
    ("replay", "log"): "fixlog", ("mapping check", "log"): "fixlog",
}  # fmt: skip
READS_DBC = "fixdbc"  # --dbc elsewhere
UNBOUNDED = {"--count"}  # numbers without an upper bound: a huge one is valid
BINARY = {"fmu"}  # samples that are binary: a non-UTF-8 byte (or a prefix) may leave them valid
VERDICTS = {"mapping check": (3,)}  # exit statuses of a verdict beyond 0 and 1 (--help)
TIRE_CSV = "slip,mu\n" + "".join(f"{g / 20:.3f},{1.1 * (1 - 2.718**-g):.4f}\n" for g in range(9))
SHEET = (
    'name = "fix_sheet"\nmass = 1500.0\nfront_axle_mass = 800.0\nrear_axle_mass = 700.0\n'
    "cg_height = 0.55\nwheelbase = 2.6\ntrack_front = 1.5\ntrack_rear = 1.5\n"
    'rolling_radius = 0.31\ndrive = "FWD"\nsteering_ratio = 15.0\n'
)
CAMPAIGN = (
    'name = "prop"\nduration = 0.05\n[sweep]\nscenarios = ["paper_braking_in_turn"]\n'
    'models = ["twotrack"]\nmodes = ["paper"]\nsensors = ["ideal"]\nseeds = [0, 1]\n'
)
INI = "[default]\ninterface = virtual\nchannel = prop-ini\n"
SAMPLES: dict[str, Path | str] = {  # a file, or (str) the text of one
    "params": ROOT / "ecu/observer/params/cr_vehicle2.toml",
    "scenario": ROOT / "plant/scenarios/step_steer.toml",
    "sensors": DATA / "plant_sensors/sensors_example.toml",
    "faults": DATA / "faults/mixed.toml",
    "tol": ROOT / "tools/hil/tolerances/default.toml",
    "fixlog": DATA / "replay/fixcar.log",
    "fixdbc": DATA / "replay/fixcar.dbc",
    "fixmap": DATA / "replay/fixcar.toml",
    "ownlog": DATA / "inspect/frames.log",
    "owndbc": ROOT / "dbc/vecu_inputs.dbc",
    "csv": TIRE_CSV, "sheet": SHEET, "spec": CAMPAIGN, "ini": INI,
    "generic": "# a file of text\nkey = 1.5\n",
}  # fmt: skip
# made once per session by the test (a run, a bench result, an FMU, a campaign folder)
SESSION = ("run", "runlog", "benchjson", "fmu", "campdir")
TEXT_SUFFIX = {"params": ".toml", "scenario": ".toml", "sensors": ".toml", "faults": ".toml",
               "tol": ".toml", "fixmap": ".toml", "sheet": ".toml", "spec": ".toml",
               "fixlog": ".log", "ownlog": ".log", "runlog": ".log", "fixdbc": ".dbc",
               "owndbc": ".dbc", "csv": ".csv", "ini": ".ini", "benchjson": ".json",
               "generic": ".toml", "fmu": ".fmu"}  # fmt: skip


# --- the parser -----------------------------------------------------------------------
def _leaves(parser: argparse.ArgumentParser, path: list[str]):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield " ".join(path), parser
        return
    for name, sub in subs[0].choices.items():
        yield from _leaves(sub, [*path, name])


def commands() -> dict[str, argparse.ArgumentParser]:
    """Every leaf subcommand ("run", "mapping check", ...) of ``vecu`` and its parser."""
    top = build_parser()
    names = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction)).choices
    out = {}
    for name in names:
        sub = next(a for a in build_parser(name)._actions
                   if isinstance(a, argparse._SubParsersAction)).choices[name]  # fmt: skip
        out.update(_leaves(sub, [name]))
    return out


@dataclass(frozen=True)
class Option:
    name: str  # "--dbc", or the dest of a positional ("source")
    kind: str  # input | output_file | output_dir | number | text
    positional: bool
    reads: str = "generic"  # the sample an input reads
    choices: tuple = ()


def classify(cmd: str, action: argparse.Action) -> Option | None:
    """How the test feeds ``action`` (None: a flag, or --help)."""
    if action.nargs == 0 or isinstance(action, argparse._HelpAction):
        return None
    pos = not action.option_strings
    name = action.dest if pos else max(action.option_strings, key=len)
    short = action.option_strings[0] if action.option_strings else name
    meta = str(action.metavar or "")
    tname = getattr(action.type, "__name__", "")
    if name in OUTPUTS.get(cmd, ()) or short in OUTPUTS.get(cmd, ()):
        return Option(short if short == "-o" else name,
                      "output_dir" if "DIR" in meta else "output_file", pos)  # fmt: skip
    if tname in ("int", "float", "number", "integer", "_priority", "_cpu"):
        return Option(name, "number", pos, choices=tuple(action.choices or ()))
    names_file = re.search(r"FILE|LOG|RUN|DIR|SPEC\.|\.toml|\.json", meta)
    if tname == "Path" or names_file or name == "fmu":
        reads = READS_IN.get((cmd, name)) or READS.get(name)
        reads = reads or (READS_DBC if name == "--dbc" else "generic")
        return Option(name, "input", pos, reads)
    return Option(name, "text", pos, choices=tuple(action.choices or ()))


def options(parser: argparse.ArgumentParser, cmd: str) -> list[Option]:
    return [o for a in parser._actions if (o := classify(cmd, a)) is not None]


def with_value(base: list[str], opt: Option, value: str) -> list[str]:
    """``base`` with ``opt`` set to ``value``: a positional replaces its sample's placeholder
    (or is added), an option replaces its value in ``base`` (or is added)."""
    argv = list(base)
    key = opt.name if not opt.positional else "{" + opt.reads + "}"
    if key in argv:
        argv[argv.index(key) + (0 if opt.positional else 1)] = value
        return argv
    return [*argv, value] if opt.positional else [*argv, opt.name, value]


# --- bad values -------------------------------------------------------------------------
NOT_NUMBERS = ["nan", "NaN", "-nan", "inf", "+inf", "-inf", "Infinity", "1e999", "-1e999",
               "", "abc", "0x", "1e", "--", "1,5", "5 s", "0b2", "\x1b[2J"]  # fmt: skip


def bad_numbers(opt: Option) -> st.SearchStrategy[str]:
    """Values no number option accepts: not finite, not a number, negative, huge."""
    huge = st.integers(10**13, 10**400).map(str) | st.floats(1e13, 1e308).map(repr)
    parts = [
        st.sampled_from(NOT_NUMBERS),
        st.integers(max_value=-1).map(str),
        st.floats(max_value=-1e-6, allow_infinity=False).map(repr),
    ]
    if opt.name not in UNBOUNDED:
        parts.append(huge)
    return st.one_of(parts)


def bad_text(opt: Option) -> st.SearchStrategy[str]:
    """Free text: control characters, surrogates (a non-UTF-8 argv), long words."""
    chars = st.characters(codec=None, categories=("L", "N", "P", "S", "Cc", "Cs", "Zs"))
    text = st.text(chars, max_size=60).filter(lambda s: not s.startswith("-") and "\0" not in s)
    long = st.integers(1_000, 200_000).map(lambda n: "x" * n)
    out = text | long | st.sampled_from(["=", "a=", "=1", "x=\x01", "\udcff\udcfe", "/", "::"])
    if opt.choices:
        out = out.filter(lambda s: s not in map(str, opt.choices))
    return out


# file variants: the first always invalid (exit 2), the second may happen to be valid
ALWAYS_BAD = ("binary", "latin1", "folder", "missing", "under_file")
MAYBE_BAD = ("empty", "truncated", "number", "long_line", "control", "wrong_kind")
NUMBERS = re.compile(rb"(?<![A-Za-z_])-?\d+(\.\d+)?([eE][-+]?\d+)?")
REPLACEMENTS = [b"nan", b"inf", b"-inf", b"1e999", b"-1e308", b"1e308", b"-1",
                b"99999999999999999999999", b"0", b"-0.0", b"1e-320"]  # fmt: skip


@dataclass(frozen=True)
class BadFile:
    variant: str
    seed: int  # positions and bytes drawn by hypothesis, applied by ``write``
    size: int = 0  # long_line: the line's length
    other: str = ""  # wrong_kind: the sample given instead

    def write(self, sample: bytes, dst: Path) -> Path:
        """The bad file made from ``sample`` at ``dst`` (its parent exists)."""
        v, r = self.variant, self.seed
        if v == "missing":
            return dst.with_name("no-such-" + dst.name)
        if v == "folder":
            dst.mkdir()
            return dst
        if v == "under_file":
            dst.write_text("a file\n")
            return dst / ("x" + dst.suffix)
        data = {
            "binary": lambda: sample[: r % 512] + b"\x00\x9c\xff" + bytes(range(r % 256)),
            "latin1": lambda: sample[: r % (len(sample) + 1)] + b"\xe9t\xe9" + sample[r % 7 :],
            "empty": lambda: b"",
            "truncated": lambda: sample[: r % (len(sample) + 1)],
            "number": lambda: _number(sample, r),
            "long_line": lambda: _long_line(sample, r, self.size),
            "control": lambda: sample[: r % (len(sample) + 1)] + b"\x1b[2J\x07\x08\r\x7f" * 3,
            "wrong_kind": lambda: sample,
        }[v]()
        dst.write_bytes(data)
        return dst


def _number(sample: bytes, r: int) -> bytes:
    found = list(NUMBERS.finditer(sample))
    if not found:
        return sample + b"\n" + REPLACEMENTS[r % len(REPLACEMENTS)] + b"\n"
    m = found[r % len(found)]
    return sample[: m.start()] + REPLACEMENTS[(r // 7) % len(REPLACEMENTS)] + sample[m.end() :]


def _long_line(sample: bytes, r: int, size: int) -> bytes:
    cut = sample.rfind(b"\n", 0, r % (len(sample) + 1)) + 1
    return sample[:cut] + b"BO_ " + b"xy"[r % 2 :][:1] * size + b"\n" + sample[cut:]


def bad_files(max_line: int) -> st.SearchStrategy[BadFile]:
    seeds = st.integers(0, 2**31)
    return st.one_of(
        st.builds(BadFile, st.sampled_from(ALWAYS_BAD + MAYBE_BAD[:3] + ("control",)), seeds),
        st.builds(BadFile, st.just("number"), seeds),
        st.builds(BadFile, st.just("long_line"), seeds, st.integers(1_000, max_line)),
        st.builds(BadFile, st.just("wrong_kind"), seeds, other=st.sampled_from(sorted(SAMPLES))),
    )


def bad_output(kind: str) -> st.SearchStrategy[str]:
    """An output path no command may write: under a file, or a folder where a file goes."""
    return st.sampled_from(["under_file", "folder" if kind == "output_file" else "a_file"])


def copy_sample(name: str, src: Path | str, folder: Path) -> Path:
    """The sample ``name`` copied into ``folder`` (a folder sample copied whole)."""
    dst = folder / f"{name}{TEXT_SUFFIX.get(name, '')}"
    if isinstance(src, str):
        dst.write_text(src)
    elif src.is_dir():
        shutil.copytree(src, dst)
    else:
        shutil.copyfile(src, dst)
    return dst
