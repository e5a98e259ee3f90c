"""``vecu dump``: candump-style lines with decoded signals and E2E verdicts, live table, logging."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.tools.cli.argtypes import positive_int, positive_seconds
from vecu.tools.cli.busopts import HELP_EPILOG, add_bus_arguments, open_bus
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import PendingFile, check_input, check_output_file
from vecu.tools.cli.progress import KERNELS_CODEC, Progress, compile_notice
from vecu.tools.cli.shutdown import StopFlag
from vecu.tools.inspect.logio import (
    check_readable,
    check_writable_format,
    line_count,
    open_writer,
    read_log,
)

if TYPE_CHECKING:  # python-can and the decoder (numba, cantools) are imported by ``run``
    import can

    from vecu.tools.inspect.decoder import FrameDecoder
    from vecu.tools.inspect.table import MonitorTable

NAME = "dump"
HELP = "show CAN traffic (live or from a log) decoded, with E2E verdicts; log it to a file"
DESCRIPTION = f"""\
Print every frame as candump -L does, followed by the message name, the frame's E2E
verdict and state (the same per-message check the ECU runs) and the decoded signals:

  (0.010000) vcan0 0A0#...  WHEEL_SPEED_FRONT  e2e=OK state=VALID  COUNTER=1, WS_FL=12.3 rad/s

Source: a log file (.log candump, .asc, .blf, .csv, .mf4, .trc) or, without LOG, a live
python-can bus (the bus options below). Decoding uses the shipped DBCs unless --dbc is given.
--log writes the shown frames as .log (candump -L: cantools decode, canplayer), .asc, .blf or
.mf4 (needs asammdf); the file appears when the dump ends (written beside it under a temporary
name until then) and may not be the LOG read. --table shows the latest value of every signal,
message rates and E2E states instead of lines (refreshed 5 times a second live; printed once
at the end of a log). A CAN FD frame is shown as ID##FDATA and marked as ignored by the ECU.
Reading a log into a file, a pipe, --table or -q shows progress on stderr (--no-progress: none).

Examples:
  vecu dump runs/paper_braking_in_turn-mb-seed0/traffic.log --filter EST_VEHICLE_SPEED
  vecu dump --interface socketcan --channel vcan0 --table
  vecu dump --interface udp_multicast --channel 239.74.163.2 --duration 10 --log run.blf
  vecu dump car.log --dbc car.dbc --filter 0x0D4

{HELP_EPILOG}"""

TABLE_PERIOD_S = 0.2  # 5 Hz refresh of the live table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", nargs="?", type=Path, metavar="LOG", help="log file (default: live)")
    p.add_argument(
        "--dbc",
        action="append",
        type=Path,
        metavar="FILE",
        help="decode with this DBC instead of the shipped ones (repeatable)",
    )
    p.add_argument(
        "--filter",
        action="append",
        metavar="NAME|ID",
        help="show only this message (name, or hex ID like 0x0A0 or 0A0; repeatable)",
    )
    p.add_argument("--log", type=Path, metavar="FILE", help="also write the frames to FILE")
    p.add_argument("--table", action="store_true", help="live table instead of lines")
    p.add_argument("--count", type=positive_int, metavar="N", help="stop after N frames")
    p.add_argument(
        "--duration",
        type=positive_seconds,
        metavar="S",
        help="stop after S seconds (live) or S s of log",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing (with --log)")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr")
    add_bus_arguments(p)


def format_line(msg: can.Message, dec, channel: str | None = None) -> str:
    """``tools.inspect.lines.format_line``, imported when a frame is shown (not for --help)."""
    from vecu.tools.inspect.lines import format_line as line

    return line(msg, dec, channel)


def _filter_keys(decoder: FrameDecoder, names: list[str] | None) -> set[tuple[int, bool]] | None:
    if not names:
        return None
    keys = set()
    for n in names:
        key = decoder.message_id(n)
        if key is None:
            listed = [m.name for m in decoder.db.messages]
            known = ", ".join(listed[:12]) + (", ..." if len(listed) > 12 else "")
            raise UserError(
                f"--filter {n!r} is neither a message of the DBC ({known}) nor a hex frame "
                "ID from 0x000 to 0x1FFFFFFF (29 bits)"
            )
        keys.add(key)
    return keys


def _live(bus: can.BusABC, stop: Callable[[], bool], duration: float | None) -> Iterator:
    t_end = None if duration is None else time.monotonic() + duration
    while not stop() and (t_end is None or time.monotonic() < t_end):
        msg = bus.recv(0.05)
        yield msg  # None: nothing arrived (lets the table refresh)


T_MAX_S = 9.2e9  # [s] |timestamp| beyond this does not fit the int64 ns of the E2E check


class TimeFix:
    """Frames whose timestamp is not a time (NaN, inf, beyond ``T_MAX_S``) get the previous
    good frame's time, for the E2E check, the lines and the --log writers; counted."""

    def __init__(self) -> None:
        self.last = 0.0
        self.fixed = 0
        self.first: float | None = None
        self.still = True  # every good frame so far has the first one's time

    def __call__(self, msg: can.Message) -> can.Message:
        ts = msg.timestamp
        if ts is None or not math.isfinite(ts) or abs(ts) > T_MAX_S:
            msg.timestamp = self.last
            self.fixed += 1
        else:
            self.last = ts
            if self.first is None:
                self.first = ts
            elif ts != self.first:
                self.still = False
        return msg


def _bounded_log(
    frames: Iterator[can.Message],
    duration: float | None,
    fix: TimeFix,
    progress: Progress,
    stop: Callable[[], bool] = lambda: False,
) -> Iterator:
    """The log's frames up to ``duration`` s of log, until ``stop`` says so (a signal)."""
    n = 0
    try:
        for msg in frames:
            if stop():
                return
            fix(msg)
            n += 1
            if n % 1000 == 0:
                progress.update_to(n)
            first = fix.first
            if duration is not None and first is not None and msg.timestamp - first > duration:
                return
            yield msg
    finally:
        progress.update_to(n)
        frames.close()


def dump(
    frames: Iterable[can.Message | None],
    decoder: FrameDecoder,
    out,
    keys: set[tuple[int, bool]] | None = None,
    writer: can.Listener | None = None,
    table: MonitorTable | None = None,
    live: bool = False,
    count: int | None = None,
    quiet: bool = False,
) -> int:
    """Decode, show and log frames; returns the number of frames shown."""
    from vecu.tools.inspect.table import CLEAR

    shown = 0
    next_draw = time.monotonic()
    for msg in frames:
        if msg is not None:
            if keys is not None and (msg.arbitration_id, msg.is_extended_id) not in keys:
                continue
            dec = decoder.decode(msg, round((msg.timestamp or 0.0) * 1e9))
            shown += 1
            if writer is not None:
                writer.on_message_received(msg)
            if table is not None:
                table.update(msg, dec)
            elif not quiet:
                out.write(format_line(msg, dec) + "\n")
        if table is not None and live and not quiet and time.monotonic() >= next_draw:
            out.write(CLEAR + table.render())
            out.flush()
            next_draw = time.monotonic() + TABLE_PERIOD_S
        if count is not None and shown >= count:
            break
    if table is not None and not quiet:
        out.write((CLEAR if live else "") + table.render())
    return shown


def _check_log_output(args: argparse.Namespace) -> None:
    """The --log output writable and none of the inputs, before anything is read."""
    if args.log is not None:
        check_writable_format(args.log)
        inputs = [(args.source, "LOG"), *((p, "--dbc") for p in args.dbc or [])]
        check_output_file(args.log, "--log", inputs)


def _show_progress(args: argparse.Namespace) -> bool:
    """A log read into a file or pipe (or not printed) shows progress; lines on a terminal
    are their own progress."""
    if args.no_progress or args.source is None:
        return False
    return bool(args.quiet or args.table or not sys.stdout.isatty())


def run(args: argparse.Namespace) -> int:
    from vecu.tools.inspect.decoder import FrameDecoder
    from vecu.tools.inspect.table import MonitorTable

    for p in args.dbc or []:
        check_input(p, "--dbc")
    decoder = FrameDecoder(args.dbc)
    if args.source is not None:
        check_readable(args.source, "LOG")  # suffix, exists, a readable file, text if text
    _check_log_output(args)
    keys = _filter_keys(decoder, args.filter)
    table = MonitorTable() if args.table else None
    bus = None
    writer = None
    pending = PendingFile(args.log) if args.log else None
    frames: Iterable = ()
    fix = TimeFix()
    shown = _show_progress(args)
    total = line_count(args.source) if shown else None
    progress = Progress(f"vecu dump {args.source}", total, "frames", enabled=shown)
    log = None
    with StopFlag() as stop:
        progress.stopped = stop
        try:
            if args.source is not None:
                log = read_log(args.source)
                frames = _bounded_log(log, args.duration, fix, progress, stop)
            else:
                bus = open_bus(args)
                frames = _live(bus, stop, args.duration)
            writer = open_writer(pending.tmp) if pending is not None else None
            if shown or bus is not None:  # a line on a terminal would say it less well
                compile_notice("vecu dump", KERNELS_CODEC)
            n = dump(
                frames,
                decoder,
                sys.stdout,
                keys,
                writer,
                table,
                live=bus is not None,
                count=args.count,
                quiet=args.quiet,
            )
        except BrokenPipeError:  # dump | head: the reader has all it wanted
            _finish(frames, writer, bus, pending, progress, ok=True)
            sys.stderr.close()
            return 0
        except BaseException:
            _finish(frames, writer, bus, pending, progress, ok=False)
            raise
        _finish(frames, writer, bus, pending, progress, ok=True)
    if stop():
        kept = f"; {args.log} holds them" if args.log else ""
        print(f"vecu dump: interrupted: stopped by {stop.signal_name} after {n} frames{kept}",
              file=sys.stderr)  # fmt: skip
        return stop.exit_status
    _warn_log(log, fix)
    if fix.fixed:
        print(
            f"vecu dump: warning: {fix.fixed} frames have a timestamp that is not a time (NaN, "
            f"infinite or beyond {T_MAX_S:.2g} s); they were checked, shown and logged with "
            "the previous frame's time",
            file=sys.stderr,
        )
    if args.source is not None and n == 0 and keys is None:
        raise UserError(f"the log {args.source} holds no CAN frames")
    return 0


def _warn_log(log, fix: TimeFix) -> None:
    """Warnings about the log read: cut short, or its time standing still."""
    if log is None or not log.ended:  # a part of the log: --duration, --count
        return
    why = log.truncated()
    if why:
        print(f"vecu dump: warning: the log {log.path} is truncated ({why}): "
              f"log truncated after {log.count} frames", file=sys.stderr)  # fmt: skip
    if fix.still and fix.first is not None and log.count > 1:
        print(f"vecu dump: warning: all {log.count} frames of the log {log.path} have the "
              f"timestamp {fix.first:.6f} s (its time stands still)", file=sys.stderr)  # fmt: skip


def _finish(frames, writer, bus, pending, progress: Progress, ok: bool) -> None:
    """Close the source, the writer and the bus; the --log file is renamed into place when
    the dump ended normally (stopped, counted, a closed pipe) and removed after a failure."""
    close = getattr(frames, "close", None)
    if close is not None:  # a log's generator: closes the file
        close()
    progress.close()
    try:
        if writer is not None:
            writer.stop()
    finally:
        if bus is not None:
            bus.shutdown()
        if pending is not None:
            if ok:
                pending.commit()
            else:
                pending.discard()
