"""``vecu bench``: all latency and throughput benchmarks in one run (not tests)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tools.errors import UserError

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

The default run takes about 1-2 minutes; --quick is a smoke run (tests).

examples:
  vecu bench --out bench.json
  vecu bench --compare bench.json --out bench2.json
  vecu bench --quick --only codec,observer
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from tools.bench.suite import SECTIONS

    p.add_argument("--out", type=Path, metavar="FILE", help="write the results as JSON")
    p.add_argument(
        "--compare",
        type=Path,
        metavar="OLD.json",
        help="print new/old ratios against an earlier --out file",
    )
    p.add_argument("--quick", action="store_true", help="fewer repetitions (seconds, for tests)")
    p.add_argument(
        "--only", metavar="LIST", help=f"comma-separated sections of: {', '.join(SECTIONS)}"
    )


def run(args: argparse.Namespace) -> int:
    from tools.bench import suite

    old = None
    if args.compare is not None:
        try:
            old = json.loads(args.compare.read_text())
        except FileNotFoundError:
            raise UserError(f"--compare: the file {str(args.compare)!r} does not exist") from None
        except json.JSONDecodeError:
            raise UserError(
                f"--compare: {str(args.compare)!r} is not a vecu bench JSON file"
            ) from None
        if "figures" not in old:
            raise UserError(
                f"--compare: {str(args.compare)!r} has no figures (not vecu bench JSON)"
            )
    sections = suite.SECTIONS
    if args.only:
        sections = tuple(s.strip() for s in args.only.split(",") if s.strip())
        bad = [s for s in sections if s not in suite.SECTIONS]
        if bad:
            raise UserError(f"--only: unknown section {bad[0]!r}; use {', '.join(suite.SECTIONS)}")
    res = suite.run_all(
        args.quick, sections, progress=lambda s: print(f"vecu bench: {s} ...", file=sys.stderr)
    )
    print(suite.table(res))
    print(f"(wall {res['meta']['wall_s']:.1f} s)")
    if old is not None:
        print()
        print(f"against {args.compare}:")
        print(suite.compare(old, res))
    if args.out:
        args.out.write_text(json.dumps(suite.clean(res), indent=2) + "\n", encoding="utf-8")
    return 0
