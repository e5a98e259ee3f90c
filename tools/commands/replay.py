"""``vecu replay LOG``: run the observer ECU on a recorded log (ours, or another car's)."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import can

from ecu.com.codec import load_database
from ecu.observer import MODE_EXTENDED, MODE_PAPER
from ecu.runtime.ecu import ObserverEcu
from tools.busopts import HELP_EPILOG, add_bus_arguments, open_bus
from tools.errors import UserError
from tools.inspect.logio import check_readable, open_writer, read_log
from tools.replay.convert import ForeignConverter
from tools.replay.mapping import load_mapping
from tools.replay.runner import EST_KEYS, Replayer, ReplayResult
from tools.shutdown import StopFlag

NAME = "replay"
HELP = "run the observer ECU on a recorded log (ours, or another car's with a mapping)"
DESCRIPTION = f"""\
Feed a recorded log to the observer ECU, one 10 ms cycle of log time per ECU cycle, and
write what it sends (a log) and what it estimated (a CSV table).

Logs of our own bus (vecu run, vecu plant, a candump of vcan0) replay as they are; the
ECU's own frames in the log are not fed back. A log recorded on another car needs its DBC
(--dbc) and a mapping file (--mapping, TOML: which message and signal feeds each observer
input, with scale, sign and unit; see tools/mappings/subaru_motec.toml): its frames are
decoded, converted and re-encoded as our input frames with fresh E2E counters.

Writes into --out (default runs/replay-<log name>):
  ecu.log         the ECU's frames, candump -L (--log FILE for another name or format)
  estimates.csv   t, valid, est_* (and ref_* for a mapping's reference signals)
  summary.json    frames, counters

Offline (default) it runs as fast as it can; --realtime paces the cycles at 10 ms and sends
the input frames and the ECU's frames on the bus (--interface/--channel).

Examples:
  vecu replay runs/paper_braking_in_turn-mb-seed0/traffic.log
  vecu replay can_sample.log --dbc sample_can_spec.dbc --mapping subaru_motec
  vecu replay traffic.log --realtime --interface socketcan --channel vcan0

{HELP_EPILOG}"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, metavar="LOG", help="recorded log (.log .asc .blf .mf4 ...)")
    p.add_argument("--mapping", metavar="NAME|FILE", help="mapping of another car's signals")
    p.add_argument("--dbc", type=Path, metavar="FILE", help="that car's DBC (with --mapping)")
    p.add_argument(
        "--params",
        metavar="NAME|FILE",
        help="observer parameter set (default: the mapping's, else cr_vehicle2)",
    )
    p.add_argument("--mode", choices=("paper", "extended"), help="observer mode (default paper)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder")
    p.add_argument("--log", dest="out_log", type=Path, metavar="FILE", help="ECU frames log")
    p.add_argument(
        "--with-inputs", action="store_true", help="also log the input frames fed to the ECU"
    )
    p.add_argument("--realtime", action="store_true", help="pace at 10 ms onto the bus")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_bus_arguments(p)


def write_csv(path: Path, res: ReplayResult) -> None:
    refs = list(res.refs)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "valid", *[f"est_{k}" for k in EST_KEYS], *[f"ref_{k}" for k in refs]])
        for i in range(res.t.size):
            w.writerow(
                [
                    f"{res.t[i]:.3f}",
                    int(res.valid[i]),
                    *[f"{res.est[k][i]:.6g}" for k in EST_KEYS],
                    *[f"{res.refs[k][i]:.6g}" for k in refs],
                ]
            )


def build(args: argparse.Namespace, bus: can.BusABC | None) -> tuple[ObserverEcu, Replayer]:
    mapping = None
    if args.mapping:
        if args.dbc is None:
            raise UserError("--mapping needs the car's DBC: add --dbc FILE")
        db = load_database([args.dbc])
        mapping = load_mapping(args.mapping, db)
    elif args.dbc is not None:
        raise UserError("--dbc is the other car's DBC and needs --mapping FILE as well")
    mode_name = args.mode or (mapping.mode if mapping else "paper")
    config = {}
    if mapping is not None and mapping.timeout_cycles is not None:
        config["G_TIMEOUT_CYCLES"] = mapping.timeout_cycles
    params = args.params or (mapping.params_ref if mapping else "cr_vehicle2")
    ecu = ObserverEcu(
        bus,
        params=params,
        mode=MODE_EXTENDED if mode_name == "extended" else MODE_PAPER,
        publish_timing=False,
        **config,
    )
    conv = ForeignConverter(mapping, db, ecu.inputs) if mapping is not None else None
    return ecu, Replayer(ecu, conv, log_inputs=args.with_inputs)


def run(args: argparse.Namespace) -> int:
    check_readable(args.log)
    out = args.out or Path("runs") / f"replay-{args.log.stem}"
    bus = open_bus(args) if args.realtime else None
    try:
        ecu, rep = build(args, bus)
        frames = list(read_log(args.log))
        if not frames:
            raise UserError(f"the log {args.log} holds no CAN frames")
        if rep.usable(frames) == 0:
            if rep.converter is not None:
                names = ", ".join(
                    sorted({s.message for s in rep.converter.mapping.inputs.values()})
                )
                raise UserError(f"the log {args.log} has no frame of the mapped messages {names}")
            raise UserError(
                f"the log {args.log} has no frame of the ECU's input messages (0x0A0, 0x0A1, "
                "0x0B0, 0x0C0); for another car's log give --mapping and --dbc"
            )
        out.mkdir(parents=True, exist_ok=True)
        log_path = args.out_log or out / "ecu.log"
        rep.writer = open_writer(log_path)
        ecu.warm_up()
        try:
            with StopFlag() as stop:
                res = rep.run(frames, realtime=args.realtime, should_stop=stop)
        finally:
            rep.writer.stop()
    finally:
        if bus is not None:
            bus.shutdown()
    if rep.converter is not None and rep.converter.frames_used == 0:
        raise UserError(f"no frame of the mapped messages in {args.log} could be decoded")
    write_csv(out / "estimates.csv", res)
    doc = {
        "log": str(args.log),
        "mapping": args.mapping,
        "cycles": int(res.t.size),
        "duration_s": float(res.t[-1]) if res.t.size else 0.0,
        "frames_in_log": res.frames_in,
        "frames_fed": res.frames_fed,
        "frames_out": res.frames_out,
        "valid_fraction": float(res.valid.mean()) if res.valid.size else 0.0,
        "counters": res.counters,
        "wall_s": res.wall_s,
        "realtime": res.realtime,
    }
    (out / "summary.json").write_text(json.dumps(doc, indent=2, default=float))
    if args.json:
        print(json.dumps(doc, indent=2, default=float))
    else:
        c = res.counters
        print(
            f"vecu replay: {args.log}: {doc['cycles']} cycles ({doc['duration_s']:.2f} s of log), "
            f"{res.frames_fed} input frames fed, {res.frames_out} ECU frames, estimates valid "
            f"{100 * doc['valid_fraction']:.1f} % of cycles, timeouts "
            f"{sum(v for k, v in c.items() if k.startswith('timeouts_'))}, "
            f"E2E-rejected frames {c['frames_rx'] - c['frames_taken'] - c['unknown_id']}"
        )
        print(f"wrote {log_path}, {out / 'estimates.csv'}, {out / 'summary.json'}")
    return 0
