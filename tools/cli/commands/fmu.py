"""``vecu fmu``: the observer ECU as an FMI 2.0 co-simulation FMU (``tools/fmu/``)."""

from __future__ import annotations

import argparse
import tempfile
import zipfile
from pathlib import Path

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input, check_output_file, print_or_write, spec_file
from vecu.tools.cli.modes import CHOICES
from vecu.tools.cli.modes import HELP as MODE_HELP

NAME = "fmu"
HELP = "build the observer ECU as an FMI 2.0 co-simulation FMU, or document its variables"
DESCRIPTION = """\
Build the observer ECU as an FMI 2.0 co-simulation FMU (pythonfmu), to place it beside a
vehicle model in a SIL tool; or write the table of its variables.

The FMU runs the same ECU cycle as `vecu ecu`, one 10 ms cycle per communication step,
with two port sets: signal level (the physical inputs and every estimate with its validity,
in the DBC's names and SI units) and bus level (each input and output message as its
payload bytes plus a frame counter, E2E-protected as on the bus). Its parameters: params
(the vehicle set), mode, theta, port_set (signal or bus). It needs vecu installed with the
fmu extra where it runs: pip install "vecu[fmu]".

Examples:
  vecu fmu build -o vecu_ecu.fmu                         # cr_vehicle2, mode auto
  vecu fmu build --params cr_vehicle1 --mode paper -o ecu_v1.fmu
  vecu fmu build --params my_car.toml -o my_car.fmu      # packs my_car.toml in the FMU
  vecu fmu doc -o docs/FMU.md                            # the variables table (Markdown)
  vecu fmu doc vecu_ecu.fmu                              # print the table of a built FMU
docs/FMU.md says how to load the FMU in a co-simulation master (FMPy, Simulink, ...).
"""
BUILD_DESCRIPTION = """\
Write the observer ECU as an FMI 2.0 co-simulation FMU (one 10 ms ECU cycle per
communication step; ports and parameters: `vecu fmu --help`, the variables: `vecu fmu doc`).
--params is packed in the FMU as the default of its params parameter, --mode as the default
of its mode parameter; both can be changed in the master before initialisation. The FMU is
written under a temporary name and renamed; an existing -o FILE is never replaced.

Examples:
  vecu fmu build -o vecu_ecu.fmu                         # cr_vehicle2, mode auto
  vecu fmu build --params my_car.toml -o my_car.fmu      # packs my_car.toml in the FMU
"""
DOC_DESCRIPTION = """\
Print (or write with -o) the table of an FMU's variables, generated from its
modelDescription.xml: name, causality, type, unit, start value, description. Without an FMU
it documents the one `vecu fmu build` makes by default. docs/FMU.md is this table with
how to load the FMU in a co-simulation master.

Examples:
  vecu fmu doc vecu_ecu.fmu                              # print the table of a built FMU
  vecu fmu doc -o docs/FMU.md
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="build|doc", required=True)
    b = sub.add_parser("build", help="write the FMU", description=BUILD_DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    b.add_argument(
        "--params",
        default="cr_vehicle2",
        metavar="NAME|FILE",
        help="observer parameter set or TOML file, packed in the FMU as the default of its "
        "params parameter (default cr_vehicle2)",
    )
    b.add_argument("--mode", choices=CHOICES, default="auto", help=MODE_HELP)
    b.add_argument("-o", "--out", type=Path, required=True, metavar="FILE.fmu",
                   help="the FMU to write (a temporary name, then renamed)")  # fmt: skip
    d = sub.add_parser("doc", help="print or write the variables table of an FMU",
                       description=DOC_DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    d.add_argument("fmu", nargs="?", type=Path,
                   help="a built FMU (default: the default `vecu fmu build`)")  # fmt: skip
    d.add_argument("-o", "--out", type=Path, metavar="FILE.md", help="write to FILE.md")


def _build(args: argparse.Namespace) -> int:
    from vecu.tools.fmu.build import build_fmu

    params = spec_file(args.params, "--params")
    if args.out.suffix.lower() != ".fmu":
        raise UserError(f"-o {str(args.out)!r} does not end in .fmu; name the FMU FILE.fmu")
    out = check_output_file(args.out, "-o", [(params, "--params")])
    build_fmu(out, params=args.params, mode=args.mode)
    print(f"wrote {out}")
    return 0


def _doc(args: argparse.Namespace) -> int:
    from vecu.tools.fmu import doc

    out = None
    if args.out is not None:  # never over the FMU, nor over a file this command did not write
        out = check_output_file(args.out, "-o", [(args.fmu, "FMU")], header=doc.HEADER)
    if args.fmu is not None:
        check_input(args.fmu, "FMU", text=False)
        try:
            xml = doc.model_description(args.fmu)
        except zipfile.BadZipFile:
            raise UserError(
                f"{args.fmu} is not an FMU (not a zip archive); give a .fmu file"
            ) from None
        except (OSError, KeyError, ValueError) as exc:  # ValueError: UnicodeDecodeError too
            raise UserError(f"{args.fmu} is not an FMU ({exc}); give a .fmu file") from None
    else:
        from vecu.tools.fmu.build import build_fmu

        with tempfile.TemporaryDirectory(prefix="vecu-fmu-doc-") as tmp:
            xml = doc.model_description(build_fmu(Path(tmp) / "vecu_ecu.fmu"))
    print_or_write(doc.render(xml), out)
    return 0


def run(args: argparse.Namespace) -> int:
    return _build(args) if args.action == "build" else _doc(args)
