"""``vecu run``: the embedded default, plant and ECU in one process on the virtual bus."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.plant import scenarios
from vecu.tools.cli.argtypes import run_seconds
from vecu.tools.cli.fileio import json_text, refuse_inputs, spec_file
from vecu.tools.cli.modes import add_mode_argument, resolve_mode
from vecu.tools.cli.plantopts import add_plant_arguments, load_scenario, sensor_config
from vecu.tools.cli.progress import KERNELS_ECU, Progress, compile_notice, plant_kernels
from vecu.tools.cli.shutdown import StopFlag
from vecu.tools.cli.verdict import run_verdict

if TYPE_CHECKING:  # the plant, the ECU (numba) and python-can are imported by ``run``
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.rig import embedded

NAME = "run"
HELP = "run a scenario: plant + observer ECU on the embedded virtual bus, then score it"
DESCRIPTION = """\
Run a driving scenario with the plant (vehicle model + sensor models) and the
observer ECU in one process, on python-can's in-process `virtual` bus, in lockstep
(simulated time, as fast as possible, deterministic) unless --realtime is given.
At the end it prints the estimation errors against the plant's ground truth (the
paper's metrics, SPEC section 5) and the ECU's counters, and writes into --out:

  traffic.log     every frame on the bus, candump -L format (cantools decode, canplayer)
  estimates.csv   time, the sent estimates, the aligned truth and (ekf mode) each
                  estimate's stated 1-sigma (sigma_*: about 68 % of errors within it)
  summary.json    metrics, counters, timing
  report/         the paper's figures and a metrics page (vecu report; --no-report skips it)

Examples:
  vecu run                                   # the paper's braking in turn, multibody plant
  vecu run --scenario sine_with_dwell --model twotrack --seed 3
  vecu run --mode paper                      # the paper's observer, as published
  vecu run --sensors offsets                 # a gyro and an ay offset (0.5 deg/s, 0.1 m/s^2)
  vecu run --realtime --duration 3           # paced at 100 Hz on the monotonic clock
  vecu run --faults "seed=1; drop=0.01; corrupt=0.01"   # fault injection (vecu.tools.faults)
  vecu run --vary "mass=1.08; friction=0.9"  # a heavier car on a slipperier road
The default --out is runs/<scenario>-<model>-seed<N>, followed by whatever else makes the
run differ from `vecu run`'s defaults: the mode (when not the one auto picks), the sensors
(when not realistic), -vN (another vehicle), the parameter set, the faults, the variation,
the duration (-2s) and -notruth; e.g. runs/step_steer-twotrack-seed0-offsets. So two
different runs never share a folder, and the same command again replaces its own results
(a lockstep run gives the same ones). A folder that holds another run's results (its
summary.json says which) is refused, naming what differs: give another --out, or --force
to replace them. Whenever a run replaces results, the report beside them goes too (it
described the old ones): a new one is drawn, or none with --no-report.
SIGINT or SIGTERM stops the run after the current cycle; the log, the CSV and the summary
are still written, for the cycles run (no report: `vecu report DIR` draws one); it says
"interrupted" and exits with 130 (SIGINT) or 143 (SIGTERM). The files are written under
temporary names and renamed into --out when the run ends (a crash leaves the previous
results whole), and the folder is locked while the run lasts: a second run on the same
--out is refused.
Exit status: 0; 1 when no estimate was ever valid or a figure cannot be computed (the
reason is printed; such figures are null in summary.json); 2 for a usage error; 130 / 143
interrupted by SIGINT / SIGTERM.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_plant_arguments(p)
    p.add_argument(
        "--vehicle",
        type=int,
        choices=scenarios.VEHICLES,
        metavar="N",
        help="drive the scenario with CommonRoad vehicle N (1, 2, 3) instead of its own; "
        "the observer's default parameters follow (cr_vehicleN)",
    )
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help="observer parameter set or TOML file (default: the one matching the "
        "scenario's vehicle, e.g. cr_vehicle2)",
    )
    add_mode_argument(p)
    p.add_argument(
        "--duration",
        type=run_seconds,
        metavar="S",
        help="stop after S simulated seconds (default: the scenario's duration)",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace the cycles in real time (10 ms) instead of lockstep",
    )
    p.add_argument(
        "--no-truth",
        action="store_true",
        help="do not broadcast the plant's ground-truth frames on the bus",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output folder (default runs/<scenario>-<model>-seed<N>[-what else differs "
        "from the defaults], see above)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another run in --out (and the report beside them)",
    )
    p.add_argument(
        "--faults",
        metavar="SPEC|FILE",
        help="inject bus faults between the bus and the ECU: a spec such as "
        "'seed=1; drop=0.01; corrupt=0.01; flood:id=0x123,count=50' or a TOML file "
        "(see tools/faults/config.py)",
    )
    p.add_argument(
        "--vary",
        metavar="SPEC",
        help="vary the plant's car and the sensor offsets (one Monte Carlo draw of vecu "
        "campaign), e.g. 'mass=1.05; cg_height=0.97; friction=0.9; tire_stiffness=1.1; "
        "gyro_offset=0.2; ay_offset=0.05; ax_offset=0.02' (factors; offsets in deg/s and "
        "m/s^2, added to --sensors'); the ECU keeps its calibration (tools/cli/vary.py)",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress (a bar on a terminal, a line every 10 s otherwise) and no notice "
        "while the kernels compile",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--no-report", action="store_true", help="skip the report (figures and page, vecu report)"
    )


# what a run folder holds (refused when they are another run's), and what goes with them
OUTPUTS = ("traffic.log", "estimates.csv", "summary.json", "report")
# summary.json's keys that have always named a run (a folder from before "run" existed)
LEGACY_KEYS = ("scenario", "model", "seed", "sensors", "mode", "vary")


def EmbeddedRun(*args, **kwargs) -> embedded.EmbeddedRun:  # stands for the class
    """``tools.rig.embedded.EmbeddedRun``, imported when a run starts (not for ``--help``)."""
    from vecu.tools.rig.embedded import EmbeddedRun as embedded_run

    return embedded_run(*args, **kwargs)


def run_identity(args: argparse.Namespace, scenario, mode: int) -> dict:
    """What makes the results of this command line what they are (summary.json's "run"):
    the same again replaces them, another one is refused (``OutputDir.refuse_other_results``)."""
    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.rig.embedded import observer_params_for

    short = args.duration is not None and args.duration < scenario.duration
    own_file = spec_file(args.scenario, "--scenario")
    return {
        "scenario": scenario.name,
        "scenario_file": str(own_file) if own_file else None,
        "model": args.model,
        "seed": args.seed,
        "sensors": args.sensors,
        "mode": MODE_NAMES[mode],
        "params": args.params or observer_params_for(scenario.vehicle),
        "vehicle": scenario.vehicle,
        "faults": args.faults,
        "vary": args.vary,
        "duration": args.duration if short else None,
        "truth": not args.no_truth,
    }


def _slug(text: str) -> str:
    """``text`` as a part of a folder name: letters, digits and ``.@+`` kept, the rest ``_``;
    a long one shortened with a hash of the whole."""
    slug = re.sub(r"[^A-Za-z0-9.@+]+", "_", text).strip("_.") or "x"
    if len(slug) > 32:
        slug = f"{slug[:23]}_{hashlib.sha1(text.encode()).hexdigest()[:8]}"
    return slug


def _stem(spec: str) -> str:
    """A file's stem, a name as it is: a preset, a parameter set."""
    return Path(spec).stem if spec.endswith(".toml") or Path(spec).is_file() else spec


def default_out(args: argparse.Namespace, scenario, mode: int, auto_mode: int) -> Path:
    """runs/<scenario>-<model>-seed<N>, then what else differs from the defaults (the help)."""
    from vecu.ecu.observer import MODE_NAMES

    parts = [scenario.name, args.model, f"seed{args.seed}"]
    if mode != auto_mode:
        parts.append(MODE_NAMES[mode])
    if args.sensors != "realistic":
        parts.append(_stem(args.sensors))
    if args.vehicle is not None:
        parts.append(f"v{scenario.vehicle}")
    if args.params:
        parts.append(_stem(args.params))
    if args.faults:
        faults_file = spec_file(args.faults, "--faults", by_path=False)
        parts.append("faults-" + (_stem(args.faults) if faults_file else args.faults))
    if args.vary:
        parts.append("vary-" + args.vary)
    if args.duration is not None and args.duration < scenario.duration:
        parts.append(f"{args.duration:g}s")
    if args.no_truth:
        parts.append("notruth")
    return Path("runs") / "-".join(_slug(p) for p in parts)


def write_estimates_csv(path: Path, result) -> None:
    from vecu.tools.rig.embedded import ESTIMATES

    keys = [*ESTIMATES, "yaw"]
    sigma = result.sigma  # the ekf's stated 1-sigma ("nan" in the other modes)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "valid", *[f"est_{k}" for k in keys], *[f"true_{k}" for k in keys],
                    *[f"sigma_{k}" for k in sigma]])  # fmt: skip
        for i in range(result.t.size):
            w.writerow(
                [
                    f"{result.t[i]:.3f}",
                    int(result.valid[i]),
                    *[f"{result.est[k][i]:.6g}" for k in keys],
                    *[f"{result.truth[k][i]:.6g}" for k in keys],
                    *[f"{v[i]:.4g}" for v in sigma.values()],
                ]
            )


def run(args: argparse.Namespace) -> int:
    from vecu.ecu.observer import load_params
    from vecu.plant.sensors.config import PRESETS
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.cli.vary import parse_vary
    from vecu.tools.faults import load_faults
    from vecu.tools.rig.embedded import observer_params_for

    # cheap checks first: a bad file fails with one sentence before any bus is opened
    inputs = [
        (spec_file(args.faults, "--faults", by_path=False), "--faults"),
        (spec_file(args.params, "--params"), "--params"),
        (spec_file(args.scenario, "--scenario"), "--scenario"),
        (None if args.sensors in PRESETS else args.sensors, "--sensors"),
    ]
    if args.out is not None:  # before the inputs are read: --out D never holds one of them
        refuse_inputs(args.out, "--out", inputs, within=True)
    scenario = load_scenario(args.scenario)
    if args.vehicle is not None:
        scenario = dataclasses.replace(scenario, vehicle=args.vehicle)
    sensors = sensor_config(args.sensors)
    vary = parse_vary(args.vary) if args.vary else None
    if vary is not None:
        sensors = vary.sensors(sensors)
    faults = load_faults(args.faults) if args.faults else None
    if args.params:
        load_params(args.params)
    params = args.params or observer_params_for(scenario.vehicle)
    mode = resolve_mode(args.mode, params)
    out = args.out or default_out(args, scenario, mode, resolve_mode("auto", params))
    identity = run_identity(args, scenario, mode)
    # checked and locked; another run's results refused, the same run's replaced (with their
    # report: a new one is drawn below, or none) when this one is written, at its end
    with OutputDir(out, "--out", inputs, replaces=("report",)) as outdir:
        outdir.refuse_other_results(OUTPUTS, identity, legacy=LEGACY_KEYS, force=args.force)
        return _run(args, scenario, sensors, faults, outdir, mode, vary, identity)


def _run(
    args: argparse.Namespace, scenario, sensors, faults, outdir: OutputDir, mode, vary, identity
) -> int:
    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.buses.fault import bus_wrapper
    from vecu.tools.cli import summary
    from vecu.tools.faults.report import reaction_lines
    from vecu.tools.replay.consistency import line as consistency_line
    from vecu.tools.replay.consistency import of_run as consistency_of_run

    out = outdir.path
    wrap = bus_wrapper(faults) if faults else None
    if not args.no_progress:  # the kernels compile on the first cycle of a cold cache
        compile_notice("vecu run", KERNELS_ECU + plant_kernels(args.model))
    run_ = EmbeddedRun(
        scenario,
        model=args.model,
        seed=args.seed,
        sensors=sensors,
        params=args.params,
        mode=mode,
        truth=not args.no_truth,
        log_path=outdir.pending("traffic.log"),
        duration=args.duration,
        bus_wrapper=wrap,
        variation=vary.plant if vary else None,
    )
    total_s = run_.sim.duration_ns / 1e9
    bar = Progress("vecu run", total_s, "s simulated", enabled=not args.no_progress)
    with StopFlag() as stop, bar:
        bar.stopped = stop
        result = run_.run(
            realtime=args.realtime,
            progress=lambda frac: bar.update_to(frac * total_s),
            should_stop=stop,
        )
    fault_summary = wrap.last.summary() if wrap else None
    write_estimates_csv(outdir.pending("estimates.csv"), result)
    doc = {
        "scenario": scenario.name,
        "model": args.model,
        "seed": args.seed,
        "sensors": args.sensors,
        "mode": MODE_NAMES[mode],
        "params": args.params or run_.ecu.params.name,
        "vary": args.vary,
        "metrics": result.metrics,
        "counters": result.counters,
        "frames_on_bus": result.frames,
        "sim_s": result.sim_s,
        "wall_s": result.wall_s,
        "realtime": result.realtime,
        "faults": fault_summary,
        # the laws the estimates obey, from the run itself (as a replay of its log says)
        "consistency": consistency_of_run(run_.ecu.params, result),
        "stopped_by": stop.signal_name,
        "run": identity,  # what these results are of: another run's are not replaced silently
    }
    outdir.write_json("summary.json", doc)
    outdir.commit()
    if args.json:
        print(json_text(doc), end="")
    else:
        title = (
            f"vecu run: {scenario.name} on the {args.model} plant, {args.sensors} sensors, "
            f"seed {args.seed}, {MODE_NAMES[mode]} observer"
        )
        print(summary.render(result, title))
        print("\n".join(reaction_lines(result.counters, fault_summary)))
        print(consistency_line(doc["consistency"]))
        if stop():
            print(f"interrupted: stopped by {stop.signal_name} after {result.sim_s:.2f} s "
                  "simulated; the files hold the cycles run")  # fmt: skip
        print(f"\nwrote {out / 'traffic.log'}, {out / 'estimates.csv'}, {out / 'summary.json'}")
    if stop():  # cut short on request: no report (a partial run's metrics may be undefined)
        if not args.no_report and not args.json:
            print("no report: the run was interrupted (vecu report DIR draws it)")
        return stop.exit_status
    if not args.no_report:
        from vecu.tools.report.build import build_report  # matplotlib only when a report is made

        rep = build_report(out, progress=not args.no_progress)
        if not args.json:
            print(f"report: {rep.html} ({len(rep.figures)} figures in {rep.out_dir / 'figures'})")
    status, reason = run_verdict(result.metrics, result.counters, fault_summary)
    if reason:
        print(f"vecu run: {reason}", file=sys.stderr)
    return status
