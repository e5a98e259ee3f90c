"""``vecu bench``: all latency and throughput benchmarks in one run (not tests)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_output_file, read_text, write_json
from vecu.tools.cli.progress import KERNELS_CODEC, KERNELS_ECU, Progress, compile_notice

NAME = "bench"
HELP = "measure codec, observer, ECU cycle, end-to-end latency, real-time jitter, plant speed"
DESCRIPTION = """\
Run every benchmark of tools/bench/ in one process and print one table; each figure is
the median, p99 and max over many repetitions (or one number, e.g. a rate), next to what
it is compared with in the same run (cantools for the codec, the compiled observer step
for pure Python and numpy, the SPEC targets).

  codec.*            decode / encode one frame: ours (one call, and per frame of the
                     ECU's batch) vs cantools' decode_message / encode_message
  observer.step.*    one observer step: compiled, py_func, pure Python, naive numpy
  ecu.cycle          one 10 ms ECU cycle on the virtual bus (drain, 10 steps, 7 frames)
  latency.*          last input frame -> last output frame: in process, and across two
                     processes on udp_multicast (needs `ip netns`; skipped otherwise)
  realtime_1ms.*     tick jitter and deadline-miss rate at 1 ms (normal, SCHED_FIFO)
  alloc.*            allocations per ECU cycle (net, and transient allocator calls)
  plant.*.speed      simulated seconds per wall second, lockstep

The default run takes about 1-2 minutes; --quick is a smoke run (tests). The --out path is
checked before the first benchmark and written when the last one is done; it may not be the
--compare file. Progress on stderr: a bar on a terminal, a line per section otherwise.

examples:
  vecu bench --out bench.json
  vecu bench --compare bench.json --out bench2.json
  vecu bench --quick --only codec,observer
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from vecu.tools.bench.suite import SECTIONS

    p.add_argument("--out", type=Path, metavar="FILE", help="write the results as JSON")
    p.add_argument(
        "--compare",
        type=Path,
        metavar="OLD.json",
        help="print new/old ratios against an earlier --out file",
    )
    p.add_argument("--quick", action="store_true", help="fewer repetitions (seconds, for tests)")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--only", metavar="LIST", help=f"comma-separated sections of: {', '.join(SECTIONS)}"
    )


def run(args: argparse.Namespace) -> int:
    from vecu.tools.bench import suite

    old = None
    if args.compare is not None:
        try:
            old = json.loads(read_text(args.compare, "--compare"))
        except json.JSONDecodeError:
            raise UserError(
                f"--compare: {str(args.compare)!r} is not a vecu bench JSON file"
            ) from None
        if not isinstance(old, dict) or not isinstance(old.get("figures"), dict):
            raise UserError(
                f"--compare: {str(args.compare)!r} has no figures (not vecu bench JSON)"
            )
    sections = suite.SECTIONS
    if args.only is not None:  # "" is no section, not all of them
        sections = tuple(s.strip() for s in args.only.split(",") if s.strip())
        if not sections:
            raise UserError(f"--only: name one or more sections of {', '.join(suite.SECTIONS)}")
        bad = [s for s in sections if s not in suite.SECTIONS]
        if bad:
            raise UserError(f"--only: unknown section {bad[0]!r}; use {', '.join(suite.SECTIONS)}")
    if args.out is not None:
        check_output_file(args.out, "--out", [(args.compare, "--compare")])
    bar = Progress("vecu bench", len(sections), "sections", enabled=not args.no_progress, every_s=0)
    if not args.no_progress:
        compile_notice("vecu bench", KERNELS_ECU + KERNELS_CODEC)
    with bar:
        res = suite.run_all(
            args.quick, sections, progress=lambda name: bar.update_to(sections.index(name), name)
        )
        bar.update_to(len(sections))
    print(suite.table(res))
    print(f"(wall {res['meta']['wall_s']:.1f} s)")
    if old is not None:
        print()
        print(f"against {args.compare}:")
        print(suite.compare(old, res))
    if args.out:
        write_json(args.out, suite.clean(res))
    return 0
