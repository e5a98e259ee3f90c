"""argparse ``type=`` functions for numbers: finite and in range, or one sentence with the range.

``positive_seconds``  seconds in (0, 1e6] (``--gap``, ``--wait``, a log's ``--duration``)
``run_seconds``       a run's time in [0.01, 1e6] s: at least one 10 ms ECU cycle, at most ~11.6
                      days (``--duration`` of ``run``, ``plant``, ``ecu``, ``identify``)
``nonnegative_seconds``  a finite number of seconds >= 0 (``--gap-at``)
``seed``              an integer 0 .. 2**32 - 1 (numpy's and the sensor models' seed range)
``positive_int``      an integer >= 1 (``--count``)
``int_range(lo, hi)``, ``float_range(lo, hi, lo_open)``  the general forms

argparse turns the ``ArgumentTypeError`` into ``vecu CMD: error: argument --X: <message>``
and exit status 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

SEED_MAX = 2**32 - 1
CYCLE_S = 0.01  # [s] one ECU cycle: the shortest run that computes anything
SECONDS_MAX = 1e6  # [s] ~11.6 days: the longest time option (its nanoseconds stay an int64)


def _span(lo: float | None, hi: float | None, lo_open: bool) -> str:
    def f(v: float) -> str:
        return str(v) if isinstance(v, int) else f"{v:.15g}"

    if hi is None:
        return "" if lo is None else f"{'>' if lo_open else '>='} {f(lo)}"
    if lo is None:
        return f"<= {f(hi)}"
    return f"in {'(' if lo_open else '['}{f(lo)}, {f(hi)}]"


def float_range(
    lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, unit: str = ""
) -> Callable[[str], float]:
    """A type for a finite float in [lo, hi] (``lo_open``: lo excluded)."""
    what = f"a finite number{f' of {unit}' if unit else ''} {_span(lo, hi, lo_open)}"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        bad = (
            not math.isfinite(v)
            or (lo is not None and (v <= lo if lo_open else v < lo))
            or (hi is not None and v > hi)
        )
        if bad:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return v

    parse.__name__ = "number"
    return parse


def int_range(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """A type for an integer in [lo, hi] (decimal, or hex with 0x)."""
    span = _span(lo, hi, False)

    def parse(text: str) -> int:
        try:
            v = int(text, 16) if text.strip().lower().startswith("0x") else int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer {span}, got {text!r}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be an integer {span}, got {text!r}")
        return v

    parse.__name__ = "integer"
    return parse


positive_seconds = float_range(0.0, SECONDS_MAX, lo_open=True, unit="seconds")
nonnegative_seconds = float_range(0.0, SECONDS_MAX, unit="seconds")
run_seconds = float_range(CYCLE_S, SECONDS_MAX, unit="seconds")
seed = int_range(0, SEED_MAX)
positive_int = int_range(1, None)
