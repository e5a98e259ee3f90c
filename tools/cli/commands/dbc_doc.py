"""``vecu dbc-doc``: the bit layout and quantization table of the DBC files, generated.

The table in ``dbc/LAYOUT.md`` is this command's output; a test fails when it is stale.
"""

from __future__ import annotations

import argparse
import sysconfig
from collections.abc import Iterable
from pathlib import Path

from vecu import dbc
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_dbc, check_output_file, print_or_write, require_messages

NAME = "dbc-doc"
HELP = "print or write the bit-layout and quantization table of the DBC files"
DESCRIPTION = """\
Generate the Markdown table of every message and signal: ID, cycle time, E2E Data
ID, bit position, width, LSB (resolution), range, unit, invalid raw value, meaning.

  vecu dbc-doc                       # write dbc/LAYOUT.md from the shipped DBCs
  vecu dbc-doc --stdout my_car.dbc   # print the table of any little-endian DBC
"""


def _fmt(v) -> str:
    if v is None:
        return ""
    f = float(v)
    return f"{int(f)}" if f.is_integer() else f"{f:.10g}"


def render_layout(paths: Iterable[Path]) -> str:
    """The Markdown layout table of the DBC files ``paths``."""
    from vecu.ecu.com.codec import load_database  # cantools and the codec's kernels: not for --help

    out = [
        "# Bus contract: bit layout and quantization",
        "",
        "Generated from the DBC files by `vecu dbc-doc`; do not edit by hand.",
        "Classic CAN, 11-bit IDs, 8-byte frames, little-endian (Intel) signals; bit k is",
        "bit k % 8 of byte k // 8. Physical = raw * LSB + offset. Bytes 0-1 of every frame",
        "are the E2E header (CRC-8, counter 0..14).",
        "",
    ]
    for p in paths:
        db = load_database([p])
        require_messages(db, p, "DBC")
        out += [f"## {Path(p).name}", ""]
        for m in db.messages:
            attrs = m.dbc.attributes if m.dbc else {}
            data_id = attrs["E2E_DataID"].value if "E2E_DataID" in attrs else m.frame_id
            out += [
                f"### 0x{m.frame_id:03X} {m.name}",
                "",
                f"{m.comment or ''} Sender: {', '.join(m.senders) or '-'}; cycle "
                f"{m.cycle_time} ms; E2E Data ID 0x{int(data_id):04X}; {m.length} bytes.",
                "",
                "| signal | bits | width | signed | LSB | offset | range | unit | invalid raw |",
                "|---|---|---|---|---|---|---|---|---|",
            ]
            for s in m.signals:
                inv = (
                    s.dbc.attributes["InvalidRaw"].value
                    if s.dbc and "InvalidRaw" in s.dbc.attributes
                    else "-"
                )
                out.append(
                    f"| {s.name} | {s.start}..{s.start + s.length - 1} | {s.length} | "
                    f"{'yes' if s.is_signed else 'no'} | {_fmt(s.scale)} | {_fmt(s.offset)} | "
                    f"{_fmt(s.minimum)} .. {_fmt(s.maximum)} | {s.unit or ''} | {inv} |"
                )
            out.append("")
            for s in m.signals:
                values = ""
                if s.choices:
                    pairs = ", ".join(f"{k} = {v}" for k, v in s.choices.items())
                    values = f" Values: {pairs}."
                out.append(f"- `{s.name}`: {s.comment}{values}")
            out.append("")
    return "\n".join(out).rstrip() + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dbc", nargs="*", type=Path, help="DBC files (default: the shipped ones)")
    p.add_argument("--stdout", action="store_true", help="print instead of writing dbc/LAYOUT.md")


def installed(path: Path) -> bool:
    """Whether ``path`` is in an installed copy (site-packages), not a source tree."""
    sites = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    return any(p in ("site-packages", "dist-packages") for p in Path(path).parts) or any(
        Path(path).resolve().is_relative_to(Path(s).resolve()) for s in sites
    )


def run(args: argparse.Namespace) -> int:
    for p in args.dbc:
        check_dbc(p, "DBC")
    paths = args.dbc or dbc.all_paths()
    target = None
    if not (args.stdout or args.dbc):
        if installed(dbc.path(dbc.INPUTS)):
            raise UserError(
                "the shipped DBC files are installed, and vecu writes nothing into "
                "site-packages: print the table with --stdout (> LAYOUT.md)"
            )
        try:
            target = check_output_file(dbc.path(dbc.INPUTS).parent / "LAYOUT.md")
        except UserError as exc:
            raise UserError(f"{exc}; print the table with --stdout instead") from None
    print_or_write(render_layout(paths), target)
    return 0
