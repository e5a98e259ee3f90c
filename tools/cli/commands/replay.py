"""``vecu replay LOG``: run the observer ECU on a recorded log (ours, or another car's)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.tools.cli.argtypes import SECONDS_MAX
from vecu.tools.cli.busopts import HELP_EPILOG, add_bus_arguments
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.modes import CHOICES
from vecu.tools.cli.modes import HELP as MODE_HELP
from vecu.tools.replay.timeline import DEFAULT_MAX_GAP_S

if TYPE_CHECKING:  # the work's modules (numba, python-can, the ECU) are imported by ``run``
    import can

    from vecu.ecu.runtime.ecu import ObserverEcu
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.replay import runner
    from vecu.tools.replay.logsource import LogSource
    from vecu.tools.replay.runner import ReplayResult

NAME = "replay"
HELP = "run the observer ECU on a recorded log (ours, or another car's with a mapping)"
DESCRIPTION = f"""\
Feed a recorded log to the observer ECU, one 10 ms cycle of log time per ECU cycle, and
write what it sends (a log) and what it estimated (a CSV table).

Logs of our own bus (vecu run, vecu plant, a candump of vcan0) replay as they are; the
ECU's own frames in the log are not fed back. A log recorded on another car needs its DBC
(--dbc) and a mapping file (--mapping, TOML: which message and signal feeds each observer
input, with unit, scale, offset, sign and channel; see tools/mapping/cars/subaru_motec.toml and
`vecu mapping check/suggest`): its frames are decoded, converted and re-encoded as our input
frames with fresh E2E counters. The log is read once, streaming (bounded memory).

Timestamps: a NaN/inf timestamp, a jump back of more than a few ms or a jump forward of more
than --max-gap seconds starts a new segment, where the ECU is re-initialised (listed in the
summary); frames out of order by a few ms are sorted back. An input never seen, or seen far
below the rate the ECU needs, ends the replay with exit 2 naming it (--allow-missing to run
anyway); an input that covers only part of the log is a warning.

Writes into --out (default runs/replay-<log name>, or runs/replay-<its folder>-<log name>
for a log outside the current folder: runs/replay-paper_braking_in_turn-mb-seed0-traffic for
a run's traffic.log), each file renamed into place only when the replay succeeded (never
over an input, nor into a folder holding one; the folder is locked while the replay lasts:
a second replay into it is refused; the report of an earlier replay there is removed):
  ecu.log         the ECU's frames, candump -L (--log FILE for another name or format)
  estimates.csv   t, valid, est_*, ref_* (a mapping's references, in SI units), segment,
                  q_* (the ECU's quality of each estimate: 0 VALID, 1 DEGRADED, 2 INVALID)
  estimates.units.json  each column of estimates.csv: its unit and what it is
  summary.json    frames, segments, inputs seen, counters (E2E by name), stopped_by;
                  for a log of our bus with truth frames (vecu run's traffic.log) also
                  metrics: the estimates scored against that truth as vecu run scores them

Offline (default) it runs as fast as it can; --realtime paces the cycles at 10 ms and sends
the input frames and the ECU's frames on the bus (--interface/--channel). SIGINT or SIGTERM
stops after the current cycle; the files are written for the cycles run, the summary says
"interrupted" and the exit status is 130 (SIGINT) or 143 (SIGTERM).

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
        help="observer parameter set (default: the mapping's, else cr_vehicle2); overrides "
        "the mapping's",
    )
    p.add_argument("--mode", choices=CHOICES, default=None,
                   help=MODE_HELP + "; a mapping may name one (its 'mode' key)")  # fmt: skip
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder")
    p.add_argument("--log", dest="out_log", type=Path, metavar="FILE", help="ECU frames log")
    p.add_argument(
        "--with-inputs", action="store_true", help="also log the input frames fed to the ECU"
    )
    p.add_argument(
        "--cycles-from-first-frame",
        action="store_true",
        help="start the ECU's 10 ms cycles at the log's first frame; by default they are "
        "placed between the senders' bursts, so that frames of one instant sent a few ms "
        "apart (another sender's phase) meet in one cycle",
    )
    p.add_argument(
        "--max-gap",
        type=float,
        default=DEFAULT_MAX_GAP_S,
        metavar="S",
        help=f"a silence longer than S seconds starts a new segment ({DEFAULT_MAX_GAP_S:g})",
    )
    p.add_argument(
        "--allow-missing",
        action="store_true",
        help="replay even when an input is never seen or far too slow (its estimates stay "
        "invalid): for looking at a partial log",
    )
    p.add_argument("--realtime", action="store_true", help="pace at 10 ms onto the bus")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_bus_arguments(p)


def Replayer(*args, **kwargs) -> runner.Replayer:  # stands for the class (a test patches it)
    """``tools.replay.runner.Replayer``, imported when a replay starts (not for ``--help``)."""
    from vecu.tools.replay.runner import Replayer as replayer

    return replayer(*args, **kwargs)


def _warn(text: str) -> None:
    print(f"vecu replay: warning: {text}", file=sys.stderr)


def _inputs(args: argparse.Namespace, mapping, params_file) -> list:
    """Every file the replay reads, with its option: no output may be one of them."""
    own = Path(mapping.params_ref) if mapping else None  # the mapping's parameter file
    return [
        (args.log, "LOG"),
        (args.dbc, "--dbc"),
        (mapping.path if mapping else None, "--mapping"),
        (params_file, "--params"),
        (own if own is not None and own.is_file() else None, "the mapping's params"),
    ]


def run(args: argparse.Namespace) -> int:
    from vecu.tools.replay.exitgc import freeze_at_exit

    freeze_at_exit()  # the process ends without walking numba's objects (exitgc)
    return replay_log(args)


def replay_log(args: argparse.Namespace) -> int:
    """The replay ``run`` does, without the exit handler (``vecu warmup`` runs it in its
    own process: ``tools.replay.warm``)."""
    from vecu.tools.cli.fileio import check_output_file, spec_file
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.cli.progress import KERNELS_CODEC, KERNELS_ECU, KERNELS_REPLAY, compile_notice
    from vecu.tools.inspect.logio import check_readable, check_writable_format
    from vecu.tools.mapping.setup import load_foreign

    check_readable(args.log)
    given = [o for o in BUS_OPTIONS if getattr(args, o.lstrip("-").replace("-", "_"), None)]
    if given and not args.realtime:  # offline, no bus is opened: the option would be ignored
        raise UserError(f"{given[0]} goes with --realtime (the bus the replay sends onto)")
    if not (math.isfinite(args.max_gap) and 0 < args.max_gap <= SECONDS_MAX):
        raise UserError(f"--max-gap must be a positive number of seconds up to "
                        f"{SECONDS_MAX:g}, got {args.max_gap}")  # fmt: skip
    params_file = spec_file(args.params, "--params")
    foreign = load_foreign(args.mapping, args.dbc, args.params)
    mapping = foreign.mapping if foreign else None
    out = args.out or default_out(args.log)
    inputs = _inputs(args, mapping, params_file)
    if args.out_log is not None:
        check_output_file(args.out_log, "--log", inputs)
        check_writable_format(args.out_log)
    warnings = list(foreign.warnings) if foreign else []
    # checked and locked; renamed in at the end, an earlier replay's report removed then
    with OutputDir(out, "--out", inputs, replaces=("report",)) as od:
        # a cold cache: said, with the measured duration and a line every 10 s (progress)
        compile_notice("vecu replay", KERNELS_ECU + KERNELS_CODEC + KERNELS_REPLAY)
        return _replay(args, foreign, od, warnings)


def default_out(log: Path) -> Path:
    """runs/replay-<log stem>, with the name of the log's folder before it when that is not
    the current one: every run's log is a traffic.log, each replay of one gets its own."""
    folder = log.resolve().parent
    if folder == Path.cwd().resolve():
        return Path("runs") / f"replay-{log.stem}"
    return Path("runs") / f"replay-{folder.name}-{log.stem}"


def _replay(args: argparse.Namespace, foreign, od: OutputDir, warnings: list[str]) -> int:
    from vecu.tools.cli.busopts import open_bus
    from vecu.tools.cli.fileio import PendingFile, json_text
    from vecu.tools.cli.shutdown import StopFlag
    from vecu.tools.inspect.logio import open_writer
    from vecu.tools.mapping.convert import ForeignConverter
    from vecu.tools.replay.candump import CandumpWriter
    from vecu.tools.replay.columns import UNITS_NAME, units_doc
    from vecu.tools.replay.logsource import LogSource
    from vecu.tools.replay.runner import EST_KEYS
    from vecu.tools.replay.sinks import CsvSink
    from vecu.tools.replay.truth import TruthScore

    mapping = foreign.mapping if foreign else None
    out = od.path
    log_path = args.out_log or out / "ecu.log"
    bus = open_bus(args) if args.realtime else None
    own_log = PendingFile(args.out_log) if args.out_log is not None else None
    frames = LogSource(args.log)
    try:
        ecu = _ecu(args, mapping, bus, frames)
        conv = ForeignConverter(mapping, foreign.db, ecu.inputs) if mapping else None
        refs = list(mapping.reference) if mapping else []
        sink = CsvSink(od.pending("estimates.csv"), refs)
        tmp_log = own_log.tmp if own_log is not None else od.pending("ecu.log")
        writer = CandumpWriter(tmp_log) if tmp_log.suffix == ".log" else open_writer(tmp_log)
        truth = TruthScore(EST_KEYS) if conv is None else None
        rep = Replayer(ecu, conv, writer=writer, log_inputs=args.with_inputs,
                       max_gap_s=args.max_gap, sink=sink, truth=truth,
                       label=f"the log {args.log}",
                       align=not args.cycles_from_first_frame)  # fmt: skip
        if args.realtime:  # the first deadline must not wait for a kernel (offline: no need)
            ecu.warm_up()
        try:
            with StopFlag() as stop:
                res = rep.run(frames, realtime=args.realtime, should_stop=stop)
        finally:
            writer.stop()
            sink.close()
        doc = _check_and_summarise(args, rep, res, warnings, stop.signal_name, ecu)
        cut = frames.truncated() if frames.ended else None
        if cut:
            doc["warnings"].append(f"the log {args.log} is truncated ({cut}): log truncated "
                                   f"after {frames.count} frames")  # fmt: skip
        doc["metrics"] = truth.metrics() if truth is not None else None
        doc["consistency"] = rep.consistency.result()
        doc["warnings"] += [f"physics consistency: {f}" for f in doc["consistency"]["fails"]]
        od.write_json(UNITS_NAME, units_doc(EST_KEYS, doc["reference_units"], ecu.outputs.db))
        od.write_json("summary.json", doc)  # standard JSON (no NaN)
        od.commit()
        if own_log is not None:
            own_log.commit()
    finally:
        if own_log is not None:
            own_log.discard()  # nothing left after a failure (a no-op after the commit)
        if bus is not None:
            bus.shutdown()
    for w in doc["warnings"]:  # the DBC's and mapping's too: a refused replay is one sentence
        _warn(w)
    if args.json:
        print(json_text(doc))
    else:
        _print(args, doc, res)
        print(f"wrote {log_path}, {out / 'estimates.csv'} ({UNITS_NAME}), {out / 'summary.json'}")
    return stop.exit_status or 0


BUS_OPTIONS = ("--interface", "--channel", "--bitrate", "--bus-config", "--bus-opt")
STATUS_ID = 0x320  # ECU_STATUS: OBSERVER_MODE is bits 12..13 (byte 1, high nibble's low 2 bits)
SCAN_FRAMES = 5000  # frames of an own log looked at for the recorded ECU's mode


def _recorded_mode(frames: LogSource) -> str:
    """An own log replays with the mode its ECU ran in (the first ECU_STATUS frame of its
    first ``SCAN_FRAMES``), else ``auto``."""
    import numpy as np

    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.replay.frameblock import EXTENDED

    b = frames.head(SCAN_FRAMES)
    hit = np.flatnonzero((b.fid == STATUS_ID) & ((b.flags & EXTENDED) == 0) & (b.length >= 2))
    if hit.size == 0:
        return "auto"
    code = (int(b.data[hit[0], 1]) >> 4) & 3
    return MODE_NAMES[code] if code < len(MODE_NAMES) else "auto"


def _ecu(args, mapping, bus: can.BusABC | None, frames: LogSource) -> ObserverEcu:
    from vecu.ecu.runtime.ecu import ObserverEcu
    from vecu.tools.cli.modes import resolve_mode

    mode_name = args.mode or (mapping.mode if mapping else _recorded_mode(frames))
    config = {}
    if mapping is not None and mapping.timeout_cycles is not None:
        config["G_TIMEOUT_CYCLES"] = mapping.timeout_cycles
    params = mapping.params_ref if mapping else (args.params or "cr_vehicle2")
    mode = resolve_mode(mode_name, params)
    return ObserverEcu(bus, params=params, mode=mode, publish_timing=False, **config)


def _check_and_summarise(args, rep: runner.Replayer, res: ReplayResult, warnings, stopped_by, ecu):
    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.mapping.convert import OUR_MESSAGES
    from vecu.tools.replay import counters as cnt
    from vecu.tools.replay.coverage import judge
    from vecu.tools.replay.phase import describe as describe_phase

    tl, conv = res.timeline, rep.converter
    if res.frames_in == 0:
        raise UserError(f"the log {args.log} holds no CAN frames")
    if not tl.segments:
        raise UserError(f"the log {args.log} has no frame with a finite timestamp")
    streams = res.streams
    if conv is not None:
        inputs_of: dict[int, list[str]] = {}
        for name, src in conv.mapping.inputs.items():
            key = (src.frame_id, src.extended)
            si = conv.stream_index(key, src.channel)
            inputs_of.setdefault(si, []).append(name)
        timeout = conv.mapping.timeout_cycles or 3.0
    else:
        inputs_of = {i: [n for n, _sig in OUR_MESSAGES[s.message]] for i, s in enumerate(streams)}
        timeout = 3.0
    if stopped_by is None and all(streams[i].frames == 0 for i in inputs_of):
        if conv is not None:
            names = ", ".join(sorted({s.message for s in conv.mapping.inputs.values()}))
            raise UserError(f"the log {args.log} has no frame of the mapped messages {names}")
        raise UserError(
            f"the log {args.log} has no frame of the ECU's input messages (0x0A0, 0x0A1, "
            "0x0B0, 0x0C0); for another car's log give --mapping and --dbc"
        )
    cov = judge(streams, inputs_of, res.duration_s, timeout, res.ids_seen,
                conv.other_channel if conv else None)  # fmt: skip
    if cov.errors and stopped_by is None and not args.allow_missing:
        raise UserError(cov.errors[0] + ("; also " + cov.errors[1] if len(cov.errors) > 1 else ""))
    if conv is not None and conv.frames_used == 0 and stopped_by is None:
        raise UserError(f"no frame of the mapped messages in {args.log} could be decoded")
    warnings = [*warnings, *(cov.errors if args.allow_missing else []), *cov.warnings]
    if len(tl.segments) > 1:
        warnings.append(
            f"the log splits into {len(tl.segments)} segments ({tl.gaps} gaps > "
            f"{tl.max_gap_s:g} s, {tl.backward_jumps} backward jumps, "
            f"{tl.nonfinite} frames with a non-finite timestamp); the ECU was re-initialised "
            "at each (summary.json: segments)"
        )
    if tl.reordered:
        warnings.append(f"{tl.reordered} frames were out of time order by a few ms and sorted")
    if conv is not None:
        for label, n in conv.other_channel.items():
            warnings.append(f"{n} frames of {label} on other channels were ignored")
        if conv.frames_undecodable:
            warnings.append(f"{conv.frames_undecodable} mapped frames were too short to decode")
    mapping = conv.mapping if conv else None
    return {
        "log": str(args.log),
        "mapping": args.mapping,
        "params": ecu.params.name,
        "mode": MODE_NAMES[ecu.mode],
        "cycles": res.cycles,
        "duration_s": res.duration_s,
        "frames_in_log": res.frames_in,
        "frames_fed": res.frames_fed,
        "frames_out": res.frames_out,
        "valid_fraction": res.valid_cycles / res.cycles if res.cycles else 0.0,
        "segments": tl.doc(),
        "cycle_phase": {**rep.phase.doc(), "summary": describe_phase(rep.phase)},
        "inputs": cov.doc,
        "reference_units": {k: s.si_unit for k, s in mapping.reference.items()} if mapping else {},
        "frames_undecodable": conv.frames_undecodable if conv else 0,
        "frames_other_channels": dict(conv.other_channel) if conv else {},
        "counters": cnt.readable(res.counters),
        "wall_s": res.wall_s,
        "realtime": res.realtime,
        "warnings": warnings,
        "stopped_by": stopped_by,
    }


def _print(args, doc: dict, res: ReplayResult) -> None:
    from vecu.tools.cli import summary
    from vecu.tools.replay.consistency import line as consistency_line

    c = res.counters
    segs = doc["segments"]["count"]
    print(
        f"vecu replay: {args.log}: {doc['cycles']} cycles ({doc['duration_s']:.2f} s of log"
        f"{f' in {segs} segments' if segs > 1 else ''}), {res.frames_fed} input frames fed, "
        f"{res.frames_out} ECU frames, estimates valid {100 * doc['valid_fraction']:.1f} % of "
        f"cycles, timeouts {sum(v for k, v in c.items() if k.startswith('timeouts_'))}, "
        f"E2E-rejected frames {c['frames_rx'] - c['frames_taken'] - c['unknown_id']}"
    )
    print(f"vehicle file {doc['params']}, {doc['mode']} mode")
    print(doc["cycle_phase"]["summary"])  # where the cycles begin (tools.replay.phase)
    if doc["metrics"]:  # the log has truth frames (vecu run's): scored as vecu run scores
        print("\n".join(summary.metrics_table(doc["metrics"], doc["mode"])))
    print(consistency_line(doc["consistency"]))
    if doc["stopped_by"]:
        print(f"interrupted: stopped by {doc['stopped_by']} after {doc['duration_s']:.2f} s of "
              "log; the files hold the cycles run")  # fmt: skip
