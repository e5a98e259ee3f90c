"""Where a ``vecu replay`` process spends its time: a child of ``replay_bench`` (not a command).

    python3 -m vecu.tools.bench.replay_split SPLIT.json replay LOG [options of vecu replay]

runs ``vecu replay`` in this process with clocks around its parts and writes their wall
times [s] as JSON: ``imports`` (every module imported, wherever), ``kernels`` (numba
loading the cached kernels, or compiling them on a cold cache), ``decode`` (the replay loop
outside the cycle kernels: reading and parsing the log, the timeline, each block's frames
looked at), ``ecu_loop`` (the compiled cycles: a foreign log's signals decoded, our frames
encoded, the ECU cycle, its outputs kept), ``writing`` (estimates.csv, ecu.log and the
JSON files) and ``setup`` (the rest: options, DBC and mapping, building the ECU, the
summary); ``inner_s`` is their sum, from this module's first line: the parent adds the
interpreter's own start (its wall minus ``inner_s``). Each moment is charged to the
innermost clock running (an import inside a kernel load counts as an import).
"""

from __future__ import annotations

import time

_T0 = time.perf_counter()

import importlib._bootstrap as _boot  # noqa: E402  (timed from the first line)
import json  # noqa: E402
import sys  # noqa: E402
from collections.abc import Callable  # noqa: E402

PARTS = ("imports", "kernels", "decode", "ecu_loop", "writing", "setup")


class Clocks:
    """Exclusive wall time per part: the innermost running part is charged."""

    def __init__(self) -> None:
        self.spent = dict.fromkeys(PARTS, 0.0)
        self._stack = ["setup"]
        self._t = _T0

    def _switch(self) -> None:
        now = time.perf_counter()
        self.spent[self._stack[-1]] += now - self._t
        self._t = now

    def wrap(self, part: str, fn: Callable) -> Callable:
        def timed(*args: object, **kwargs: object) -> object:
            self._switch()
            self._stack.append(part)
            try:
                return fn(*args, **kwargs)
            finally:
                self._switch()
                self._stack.pop()

        timed.__wrapped__ = fn  # type: ignore[attr-defined]
        return timed

    def doc(self) -> dict:
        self._switch()
        return {**{k: round(v, 4) for k, v in self.spent.items()},
                "inner_s": round(time.perf_counter() - _T0, 4)}  # fmt: skip


def _patch(clocks: Clocks) -> None:
    """The clocks around the parts (module attributes, looked up at each call)."""
    from numba.core.dispatcher import Dispatcher

    Dispatcher.compile = clocks.wrap("kernels", Dispatcher.compile)
    from vecu.ecu.runtime.ecu import ObserverEcu
    from vecu.tools.cli.fileio import PendingFile
    from vecu.tools.cli.outdir import OutputDir
    from vecu.tools.replay import runner
    from vecu.tools.replay.candump import CandumpWriter
    from vecu.tools.replay.sinks import CsvSink

    runner.Replayer.run = clocks.wrap("decode", runner.Replayer.run)
    ObserverEcu.compute = clocks.wrap("ecu_loop", ObserverEcu.compute)  # a cycle from Python
    try:  # the compiled loops of cycles (``replay.feed``, absent before them: a bench of old code)
        from vecu.tools.replay import feed
    except ImportError:
        feed = None
    for name in ("own_cycles", "foreign_cycles") if feed else ():
        setattr(feed, name, clocks.wrap("ecu_loop", getattr(feed, name)))
    CsvSink.write = clocks.wrap("writing", CsvSink.write)
    CandumpWriter.write_block = clocks.wrap("writing", CandumpWriter.write_block)
    OutputDir.write_json = clocks.wrap("writing", OutputDir.write_json)
    OutputDir.commit = clocks.wrap("writing", OutputDir.commit)
    PendingFile.commit = clocks.wrap("writing", PendingFile.commit)


def main(argv: list[str]) -> int:
    out, args = argv[0], argv[1:]
    clocks = Clocks()
    _boot._find_and_load = clocks.wrap("imports", _boot._find_and_load)
    from vecu.tools.inspect.mf4gate import defer_asammdf

    lift = defer_asammdf()  # as the CLI does, before python-can is imported
    _patch(clocks)
    from vecu.tools.cli import main as vecu

    try:
        rc = vecu(args)
    finally:
        lift()
    doc = {"exit": rc, **clocks.doc()}
    with open(out, "w") as f:
        json.dump(doc, f)
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
