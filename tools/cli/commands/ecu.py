"""``vecu ecu``: the observer ECU as its own process on any python-can bus."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from vecu.tools.cli.argtypes import run_seconds
from vecu.tools.cli.busopts import add_bus_arguments, describe_bus, open_bus
from vecu.tools.cli.fileio import check_output_file, spec_file, write_json
from vecu.tools.cli.modes import add_mode_argument, resolve_mode
from vecu.tools.cli.progress import KERNELS_ECU, compile_notice
from vecu.tools.cli.shutdown import StopFlag
from vecu.tools.rig import rtsetup

NAME = "ecu"
HELP = "run the observer ECU on a CAN bus (real time, 10 ms cycle) until stopped"
DESCRIPTION = """\
Run the observer ECU alone: every 10 ms it drains the bus, validates the input frames
(E2E, timeout, plausibility), runs 10 observer steps of 1 ms and sends its seven
output frames (torques, Fx, Fy, Fz, vehicle speeds, angles, status). It ignores its
own frames looped back and frames with IDs it does not consume, and flags frames with
its own IDs sent by another node. Stop it with Ctrl-C or SIGTERM: it shuts the bus
down cleanly and prints its counters.

Examples:
  vecu ecu --interface socketcan --channel vcan0
  vecu ecu --interface udp_multicast --channel 239.74.163.2
  vecu ecu --interface pcan --channel PCAN_USBBUS1 --bitrate 500000
Pair it with `vecu plant` on the same bus (see `vecu plant --help`).
"""

log = logging.getLogger(__name__)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_bus_arguments(p)
    p.add_argument(
        "--params",
        default="cr_vehicle2",
        metavar="NAME|FILE",
        help="observer parameter set or TOML file (default cr_vehicle2)",
    )
    add_mode_argument(p)
    p.add_argument(
        "--duration",
        type=run_seconds,
        metavar="S",
        help="stop after S seconds of real time (default: run until stopped)",
    )
    p.add_argument(
        "--faults",
        metavar="SPEC|FILE",
        help="inject bus faults between the bus and the ECU (spec or TOML file, as vecu run)",
    )
    p.add_argument(
        "--summary-json",
        type=Path,
        metavar="FILE",
        help="write the counters at exit to FILE as JSON",
    )
    rtsetup.add_realtime_arguments(p)


def run(args: argparse.Namespace) -> int:
    # the ECU (numba), the fault injector and python-can are imported here: --help is light
    from vecu.ecu.observer import load_params
    from vecu.ecu.runtime.ecu import ObserverEcu
    from vecu.ecu.runtime.loop import run_realtime
    from vecu.tools.buses.fault import FaultBus
    from vecu.tools.cli import summary
    from vecu.tools.faults import load_faults
    from vecu.tools.faults.report import reaction_lines

    # cheap checks first: a bad file or output path fails with one sentence before the bus
    # is opened (and not after the ECU ran for hours)
    inputs = [(spec_file(args.faults, "--faults", by_path=False), "--faults")]
    inputs.append((spec_file(args.params, "--params"), "--params"))
    if args.summary_json:
        check_output_file(args.summary_json, "--summary-json", inputs)
    mode = resolve_mode(args.mode, args.params)
    faults = load_faults(args.faults) if args.faults else None
    load_params(args.params)
    bus = open_bus(args)
    where = describe_bus(bus, args)
    if faults is not None:
        bus = FaultBus(bus, faults)
    # the stop flag is armed before the compile, so a signal during start-up still ends
    # in the summary below rather than in a traceback
    with StopFlag() as stop:
        try:
            compile_notice("vecu ecu", KERNELS_ECU)
            ecu = ObserverEcu(bus, params=args.params, mode=mode)
            ecu.warm_up()  # compile (or load the cache) before the first deadline
            max_cycles = None if args.duration is None else round(args.duration * 100)
            print(f"vecu ecu: running on {where}; Ctrl-C to stop", file=sys.stderr)
            with rtsetup.realtime(args.rt_priority, args.cpu) as setup:
                for line in rtsetup.refusals(setup):
                    print(f"vecu ecu: {line}", file=sys.stderr)
                keeper = run_realtime(ecu, stop, max_cycles=max_cycles)
        finally:
            bus.shutdown()
    counters = ecu.counters()
    rt = keeper.summary() | {"setup": setup}
    fault_summary = bus.summary() if faults is not None else None
    print("\n".join(summary.counters_table(counters)))
    print("\n".join(reaction_lines(counters, fault_summary)))
    if stop():
        print(f"stopped by {stop.signal_name}")
    print(
        f"real time: {rt['deadline_misses']} deadline misses in {rt['cycles']} cycles, "
        f"jitter p99 {rt['jitter_p99_us']:.0f} us, max {rt['jitter_max_us']:.0f} us"
    )
    if args.summary_json:
        write_json(
            args.summary_json, {"counters": counters, "realtime": rt, "faults": fault_summary}
        )
    return 0
