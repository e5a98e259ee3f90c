"""``vecu plant``: the plant as its own process (vehicle model, sensors, CAN broadcaster).

Loop (simulated time t, integer ns, on the broadcaster's grid ``tick_ns`` = gcd of the DBC
cycle times, 10 ms with the shipped DBC):
    sim.advance_to(t)           plant steps; each step calls suite.on_plant_step (ABS edges)
    broadcaster.send_due(t)     sample the sensors, encode (DBC + E2E), send what is due
    realtime: RateKeeper.wait() absolute monotonic deadlines, misses counted
    lockstep: no waiting, simulated time as fast as the CPU allows (batch runs, tests)
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from typing import TYPE_CHECKING

from vecu import dbc
from vecu.plant import scenarios
from vecu.tools.cli.argtypes import run_seconds
from vecu.tools.cli.busopts import HELP_EPILOG, add_bus_arguments, describe_bus, open_bus
from vecu.tools.cli.plantopts import (
    add_plant_arguments,
    load_scenario,
    make_simulation,
    sensor_config,
)
from vecu.tools.cli.progress import compile_notice, plant_kernels
from vecu.tools.cli.shutdown import StopFlag
from vecu.tools.rig import rtsetup

if TYPE_CHECKING:  # the plant's models, sensors and encoders (numba, cantools) load in ``run``
    from vecu.plant.broadcaster import Broadcaster

log = logging.getLogger(__name__)

NAME = "plant"
HELP = "run the plant (vehicle model + sensors) and broadcast its CAN frames"
DESCRIPTION = f"""\
Run a scenario on a vehicle model, turn the truth into sensor readings (toothed-wheel
ABS, IMU, steering-angle sensor) and send them at the DBC cycle times: the frames of
vecu_inputs.dbc for the ECU and, unless --no-truth, the ground truth of vecu_truth.dbc
for scoring. Start the ECU (vecu ecu ...) on the same bus in another process.

examples:
  vecu plant --interface udp_multicast --channel 239.74.163.2 --scenario step_steer
  vecu plant --interface socketcan --channel vcan0 --model twotrack --seed 3
  vecu plant --lockstep --duration 2 --sensors ideal   # batch run on the virtual bus
  vecu plant --sensors my_sensors.toml   # base = "realistic", then [abs] [imu] [sas] tables
  vecu plant --sensors catalogue:gyro_stuck@3.5   # a fault case of the catalogue, onset 3.5 s
  python -m can.logger -i udp_multicast -c 239.74.163.2   # watch the frames

a sensor file with a fault (the kinds, sizes and units: plant/sensors/faults.py; a full example
with comments: tools/campaign/examples/sensor_fault.toml):
  base = "realistic"
  [[fault]]                 # one table per fault, applied in the file's order
  kind = "wheel_scale"      # the right rear wheel 1.5 % fast from 2 s on
  wheels = ["RR"]
  size = 0.015
  onset = 2.0               # [s] of simulated time; end = ... (exclusive) to stop it

scenarios: {", ".join(scenarios.names())} (or a path to a scenario .toml)

{HELP_EPILOG}
The virtual bus only reaches buses of the same process: use udp_multicast or socketcan
to feed an ECU in another process.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_plant_arguments(parser)
    parser.add_argument("--no-truth", action="store_true", help="do not send the truth frames")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--realtime",
        dest="lockstep",
        action="store_false",
        help="pace simulated time to the wall clock (default)",
    )
    mode.add_argument(
        "--lockstep",
        dest="lockstep",
        action="store_true",
        help="run simulated time as fast as possible (batch; deterministic)",
    )
    parser.add_argument(
        "--duration",
        type=run_seconds,
        metavar="S",
        help="send the frames of [0, S) s of simulated time (default: the scenario's duration)",
    )
    parser.set_defaults(lockstep=False)
    add_bus_arguments(parser)
    rtsetup.add_realtime_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from vecu.plant.broadcaster import Broadcaster
    from vecu.plant.contract.encoder import Encoder
    from vecu.plant.sensors import SensorSuite

    # cheap checks first, so a typo fails before the vehicle model compiles
    scen = load_scenario(args.scenario)
    cfg = sensor_config(args.sensors)
    inputs = Encoder.from_dbc(dbc.path(dbc.INPUTS))
    truth = None if args.no_truth else Encoder.from_dbc(dbc.path(dbc.TRUTH))
    bus = open_bus(args)
    compile_notice("vecu plant", plant_kernels(args.model))
    # SIGINT/SIGTERM end the loop after its current slot; the summary is still printed
    with StopFlag() as stop:
        try:
            if not args.lockstep:
                _warm_up(scen, args.model, cfg, args.seed)
            sim = make_simulation(scen, args.model, args.seed)
            suite = SensorSuite(cfg, seed=args.seed)
            suite.attach(sim)
            end_ns = int(sim.duration_ns)
            if args.duration is not None:
                end_ns = min(end_ns, round(args.duration * 1e9))
            bcast = Broadcaster(bus, suite, inputs, truth)
            mode = "lockstep" if args.lockstep else "realtime"
            log.info(
                "plant: scenario %s, model %s, seed %d, %s on %s",
                scen.name, args.model, args.seed, mode, describe_bus(bus, args),
            )  # fmt: skip
            wall0 = time.perf_counter()
            if args.lockstep:
                misses = _run_lockstep(sim, bcast, end_ns, stop)
            else:  # the process set-up of real-time loops (tools.rig.rtsetup), after the warm-up
                with rtsetup.realtime(args.rt_priority, args.cpu) as setup:
                    for line in rtsetup.refusals(setup):
                        print(f"vecu plant: {line}", file=sys.stderr)
                    misses = _run_realtime(sim, bcast, end_ns, stop)
            wall = time.perf_counter() - wall0
        finally:
            bus.shutdown()
    sim_s = min(end_ns, bcast.next_due_ns()) * 1e-9  # the frames cover [0, sim_s)
    print(
        f"vecu plant: {int(bcast.sent.sum())} frames over {sim_s:.3f} s simulated "
        f"({wall:.3f} s wall); send errors {bcast.send_errors}, skipped slots "
        f"{bcast.skipped}, deadline misses {misses}"
        + (f"; stopped by {stop.signal_name}" if stop() else "")
    )
    return 0


def _warm_up(scen, model: str, cfg, seed: int) -> None:
    from vecu.plant.contract.encoder import Encoder
    from vecu.plant.sensors import SensorSuite

    """Compile (or load from numba's cache) every kernel of the loop before its first
    deadline: a throw-away plant, sensors and codecs run 20 ms. Without it a cold start
    spends seconds compiling inside the real-time loop, which then skips its slots."""
    sim = make_simulation(scen, model, seed)
    suite = SensorSuite(cfg, seed=seed)
    suite.attach(sim)
    sim.advance_to(20_000_000)
    for enc in (Encoder.from_dbc(dbc.path(dbc.INPUTS)), Encoder.from_dbc(dbc.path(dbc.TRUTH))):
        enc.encode(0)
    suite.sample(sim.t_ns)


def _run_lockstep(sim, bcast: Broadcaster, end_ns: int, stop=lambda: False) -> int:
    while True:
        t = bcast.next_due_ns()
        if t >= end_ns or stop():
            return 0
        sim.advance_to(t)
        bcast.send_due(t, sim.truth)
        if sim.finished:
            return 0


def _run_realtime(sim, bcast: Broadcaster, end_ns: int, stop=lambda: False) -> int:
    from vecu.ecu.runtime.clock import RateKeeper

    keeper = RateKeeper(bcast.tick_ns)
    k = 0
    while True:
        t = k * bcast.tick_ns  # simulated time locked to the keeper's deadlines
        if t >= end_ns or stop():
            return int(keeper.misses)
        sim.advance_to(t)
        bcast.send_due(t, sim.truth)
        if sim.finished:
            return int(keeper.misses)
        skipped = keeper.skipped
        keeper.wait()
        # more than a period late: the keeper skips deadlines, simulated time jumps with it
        # (the plant catches up in advance_to, the broadcaster counts the missed slots)
        k += 1 + (keeper.skipped - skipped)
