"""Where the replay's per-cycle estimates go, a block of rows at a time.

``CsvSink`` streams them to ``estimates.csv`` (memory bounded whatever the log's length);
``MemorySink`` keeps them as arrays (tests, the API, ``vecu mapping check``). The CSV's
cells are the text Python's ``%`` gives them, written compiled (``numtext``). Each block is
(t [s after the log's first frame], segment, valid, estimates [n, EST_KEYS], references,
quality [n, EST_KEYS]: the ECU's code per estimate, 0 VALID, 1 DEGRADED, 2 INVALID).
The CSV's columns and their units: ``tools.replay.columns``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from vecu.tools.replay.columns import EST_KEYS, header
from vecu.tools.replay.numtext import conversions, write_rows
from vecu.tools.rig.run_recorder import SIGMAS


class MemorySink:
    def __init__(self, ref_names: Sequence[str] = ()) -> None:
        self.ref_names = list(ref_names)
        self._parts: list[tuple] = []

    def write(self, t, seg, valid, est, refs, quality=None, sigma=None) -> None:
        # (the stated 1-sigma is written to the CSV only)
        if quality is None:
            quality = np.full(est.shape, -1, np.int8)
        self._parts.append(
            (t.copy(), seg.copy(), valid.copy(), est.copy(), refs.copy(), quality.copy())
        )

    def result(self) -> dict:
        if not self._parts:
            est = np.zeros((0, len(EST_KEYS)))
            refs = np.zeros((0, len(self.ref_names)))
            t, seg, valid = np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int8)
            quality = np.zeros((0, len(EST_KEYS)), np.int8)
        else:
            parts = zip(*self._parts, strict=True)
            t, seg, valid, est, refs, quality = (np.concatenate(x) for x in parts)
        return {
            "t": t,
            "segment": seg,
            "valid": valid,
            "est": {k: est[:, i] for i, k in enumerate(EST_KEYS)},
            "refs": {k: refs[:, i] for i, k in enumerate(self.ref_names)},
            "quality": {k: quality[:, i] for i, k in enumerate(EST_KEYS)},
        }


class CsvSink:
    """Writes the estimates table as it goes (``close`` when done)."""

    def __init__(self, path: Path, ref_names: Sequence[str] = ()) -> None:
        self.ref_names = list(ref_names)
        self._f: TextIO = path.open("w", newline="")
        self._f.write(",".join(header(EST_KEYS, self.ref_names)) + "\n")
        n, q = len(EST_KEYS) + len(self.ref_names), len(EST_KEYS)
        self._n_sigma = len(SIGMAS)
        self._fmt = (
            "%.3f,%d," + ",".join(["%.6g"] * n) + ",%d" + ",%d" * q + ",%.4g" * self._n_sigma
        ) + "\n"
        self._kinds, self._digits = conversions(self._fmt)

    def write(self, t, seg, valid, est, refs, quality=None, sigma=None) -> None:
        """One block of rows; ``sigma`` (rows x len(SIGMAS)): the stated 1-sigma (NaN: none)."""
        if quality is None:
            quality = np.full(est.shape, -1, np.int8)
        if sigma is None:
            sigma = np.full((len(t), self._n_sigma), np.nan)
        rows = np.column_stack([t, valid, est, refs, seg, quality, sigma])
        self._f.write(write_rows(rows, self._kinds, self._digits, self._fmt))

    def close(self) -> None:
        self._f.close()
