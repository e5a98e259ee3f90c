"""One module per ``vecu`` subcommand, listed in a table that imports none of them.

``COMMANDS`` maps each subcommand NAME to its module (in this package) and its one-line
help, in the order of ``vecu --help``. ``vecu --help`` is built from this table alone, so
it loads no numba, no plant and no ECU; ``vecu NAME ...`` imports only NAME's module.

Each module exports ``NAME`` and ``HELP`` (the same as its row here: a test checks it),
``DESCRIPTION`` (the full text of ``vecu NAME --help``), ``add_arguments(parser)`` and
``run(args) -> int``. A new subcommand is a new module plus one row here.
"""

from __future__ import annotations

from typing import NamedTuple


class Command(NamedTuple):
    module: str  # module name in tools.cli.commands
    help: str  # one line for `vecu --help`


COMMANDS: dict[str, Command] = {
    "run": Command(
        "run", "run a scenario: plant + observer ECU on the embedded virtual bus, then score it"
    ),
    "plant": Command(
        "plant", "run the plant (vehicle model + sensors) and broadcast its CAN frames"
    ),
    "ecu": Command(
        "ecu", "run the observer ECU on a CAN bus (real time, 10 ms cycle) until stopped"
    ),
    "dump": Command(
        "dump",
        "show CAN traffic (live or from a log) decoded, with E2E verdicts; log it to a file",
    ),
    "replay": Command(
        "replay", "run the observer ECU on a recorded log (ours, or another car's with a mapping)"
    ),
    "mapping": Command(
        "mapping",
        "check another car's mapping against its log (signs, scales), or draft one from its DBC",
    ),
    "report": Command(
        "report",
        "the paper's figures (PNG) and a metrics page (Markdown, HTML) for a run or a replay",
    ),
    "bench": Command(
        "bench",
        "measure codec, observer, ECU cycle, end-to-end latency, real-time jitter, plant speed",
    ),
    "hil-check": Command(
        "hil_check", "check an ECU on a bus against its contract (the plant as the test bench)"
    ),
    "tirefit": Command(
        "tirefit", "fit Burckhardt c1 c2 c3 to a tire curve (CSV or CommonRoad Magic Formula)"
    ),
    "identify": Command(
        "identify",
        "calibrate the ekf estimator from runs with truth, or a car from a drive and a data sheet",
    ),
    "fmu": Command(
        "fmu", "build the observer ECU as an FMI 2.0 co-simulation FMU, or document its variables"
    ),
    "campaign": Command(
        "campaign",
        "run a sweep or a fleet of logs on dask.distributed (Parquet results, resumable, report)",
    ),
    "dbc-doc": Command(
        "dbc_doc", "print or write the bit-layout and quantization table of the DBC files"
    ),
    "warmup": Command(
        "warmup",
        "compile the numba kernels now: after an install, before a campaign, in an image build",
    ),
}
