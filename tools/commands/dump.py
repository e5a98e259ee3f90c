"""``vecu dump``: candump-style lines with decoded signals and E2E verdicts, live table, logging."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import can

from tools.busopts import HELP_EPILOG, add_bus_arguments, open_bus
from tools.errors import UserError
from tools.inspect.decoder import FrameDecoder
from tools.inspect.lines import format_line
from tools.inspect.logio import open_writer, read_log
from tools.inspect.table import CLEAR, MonitorTable
from tools.shutdown import StopFlag

NAME = "dump"
HELP = "show CAN traffic (live or from a log) decoded, with E2E verdicts; log it to a file"
DESCRIPTION = f"""\
Print every frame as candump -L does, followed by the message name, the frame's E2E
verdict and state (the same per-message check the ECU runs) and the decoded signals:

  (0.010000) vcan0 0A0#...  WHEEL_SPEED_FRONT  e2e=OK state=VALID  COUNTER=1, WS_FL=12.3 rad/s

Source: a log file (.log candump, .asc, .blf, .csv, .mf4, .trc) or, without LOG, a live
python-can bus (the bus options below). Decoding uses the shipped DBCs unless --dbc is given.
--log writes the shown frames as .log (candump -L: cantools decode, canplayer), .asc, .blf or
.mf4 (needs asammdf). --table shows the latest value of every signal, message rates and E2E
states instead of lines (refreshed 5 times a second live; printed once at the end of a log).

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
    p.add_argument("--count", type=int, metavar="N", help="stop after N frames")
    p.add_argument(
        "--duration", type=float, metavar="S", help="stop after S seconds (live) or S s of log"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing (with --log)")
    add_bus_arguments(p)


def _filter_keys(decoder: FrameDecoder, names: list[str] | None) -> set[tuple[int, bool]] | None:
    if not names:
        return None
    keys = set()
    for n in names:
        key = decoder.message_id(n)
        if key is None:
            known = ", ".join(m.name for m in decoder.db.messages)
            raise UserError(f"--filter {n!r} is neither a message of the DBC nor an ID ({known})")
        keys.add(key)
    return keys


def _live(bus: can.BusABC, stop: Callable[[], bool], duration: float | None) -> Iterator:
    t_end = None if duration is None else time.monotonic() + duration
    while not stop() and (t_end is None or time.monotonic() < t_end):
        msg = bus.recv(0.05)
        yield msg  # None: nothing arrived (lets the table refresh)


def _bounded_log(frames: Iterator[can.Message], duration: float | None) -> Iterator:
    t0 = None
    try:
        for msg in frames:
            if duration is not None:
                t0 = msg.timestamp if t0 is None else t0
                if msg.timestamp - t0 > duration:
                    return
            yield msg
    finally:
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


def run(args: argparse.Namespace) -> int:
    if args.count is not None and args.count <= 0:
        raise UserError(f"--count must be positive, got {args.count}")
    if args.duration is not None and args.duration <= 0:
        raise UserError(f"--duration must be positive, got {args.duration}")
    decoder = FrameDecoder(args.dbc)
    keys = _filter_keys(decoder, args.filter)
    table = MonitorTable() if args.table else None
    bus = None
    writer = None
    frames: Iterable = ()
    with StopFlag() as stop:
        try:
            if args.source is not None:
                frames = _bounded_log(read_log(args.source), args.duration)
            else:
                bus = open_bus(args)
                frames = _live(bus, stop, args.duration)
            writer = open_writer(args.log) if args.log else None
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
        except BrokenPipeError:  # dump | head
            sys.stderr.close()
            return 0
        finally:
            close = getattr(frames, "close", None)
            if close is not None:  # a log's generator: closes the file
                close()
            if writer is not None:
                writer.stop()
            if bus is not None:
                bus.shutdown()
    if args.source is not None and n == 0 and keys is None:
        raise UserError(f"the log {args.source} holds no CAN frames")
    return 0
