"""The CSV tables of a run or a replay folder (estimates.csv), read in blocks of rows.

``csv_blocks(path, rows)`` streams a CSV of numbers with a header row: the header, then
arrays of at most ``rows`` rows, so a table of any length costs one block's memory.
``read_table`` joins them (for tables the caller keeps whole). A failure is one sentence
naming the file (``UserError``, option RUN): text that is not UTF-8, not CSV, no rows, a
cell that is not a number or is beyond ``MAX_CELL``, a row of another length than the
header; ``whole_column`` checks a flag or code column.
"""

from __future__ import annotations

import csv
import itertools
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from vecu.tools.cli.errors import UserError

MAX_CELL = 1e12  # largest magnitude of a run table's value (times from 1e9 s, forces in N)
BLOCK_ROWS = 4096  # rows per block (41 s of 10 ms cycles)


def _rows(path: Path) -> Iterator[list[str]]:
    try:
        with path.open(newline="", encoding="utf-8") as f:
            yield from csv.reader(f)
    except UnicodeDecodeError as exc:
        raise UserError(f"RUN: {str(path)!r} is not UTF-8 text (byte {exc.start} of a "
                        "line); save it as UTF-8") from None  # fmt: skip
    except csv.Error as exc:
        raise UserError(f"RUN: {str(path)!r} is not a CSV table ({exc})") from None


def csv_rows(path: Path, limit: int | None = None) -> list[list[str]]:
    """The first ``limit`` rows of a CSV file of a run folder (all of them for None)."""
    return list(itertools.islice(_rows(path), limit))


def _numbers(path: Path, head: list[str], rows: list[list[str]], first: int) -> np.ndarray:
    """``rows`` (data rows ``first`` + 1 ...) as an array, checked (module docstring)."""
    try:
        data = np.array([[float(x) for x in r] for r in rows], dtype=np.float64)
    except ValueError:
        raise UserError(f"RUN: {str(path)!r} has a cell that is not a number") from None
    if data.ndim != 2 or data.shape[1] != len(head):
        raise UserError(f"RUN: {str(path)!r} has rows of another length than its header")
    big = np.abs(data) > MAX_CELL  # NaN (an invalid estimate) is kept; no vecu value is this
    if big.any():  # large (squares in the metrics would overflow)
        i, j = (int(k[0]) for k in np.nonzero(big))
        raise UserError(f"RUN: {str(path)!r}: {head[j]} is {data[i, j]:g} in data row "
                        f"{first + i + 1}, beyond +-{MAX_CELL:g}; is it a vecu run's "
                        "table?")  # fmt: skip
    return data


def csv_blocks(
    path: Path, rows: int | None = None
) -> tuple[list[str], Iterator[tuple[int, np.ndarray]]]:
    """The header of a CSV of numbers and an iterator of (index of the block's first data
    row, block of at most ``rows`` rows); ``UserError`` for a file without data rows (at
    once) or a bad row (when its block is read)."""
    rows = rows or BLOCK_ROWS
    it = _rows(path)
    head = next(it, None)
    first = next((r for r in it if r), None)
    if head is None or first is None:
        raise UserError(f"RUN: {str(path)!r} holds no rows")

    def blocks() -> Iterator[tuple[int, np.ndarray]]:
        done, block = 0, [first]
        for r in it:
            if not r:
                continue
            block.append(r)
            if len(block) == rows:
                yield done, _numbers(path, head, block, done)
                done, block = done + len(block), []
        if block:
            yield done, _numbers(path, head, block, done)

    return head, blocks()


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """A whole CSV of numbers with a header row: the header and the rows (checked)."""
    head, blocks = csv_blocks(path)
    return head, np.concatenate([b for _, b in blocks])


def whole_column(
    path: Path, name: str, values: np.ndarray, lo: int, hi: int, dtype=np.int8, first: int = 0
) -> np.ndarray:
    """The column ``name`` of a run's CSV as integers ``lo`` .. ``hi`` (a flag, a code, a
    segment); ``UserError`` naming the first row that holds anything else (NaN, 1e308,
    0.5). ``first``: the index of the first of ``values``' rows in the file."""
    ok = np.isfinite(values) & (values >= lo) & (values <= hi) & (values == np.floor(values))
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise UserError(f"RUN: {str(path)!r}: {name} is {values[i]:g} in data row "
                        f"{first + i + 1}; it must be an integer {lo} .. {hi}")  # fmt: skip
    return values.astype(dtype)
