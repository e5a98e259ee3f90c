"""The campaign's results: one Parquet file, one row per run, rewritten whole as runs finish.

``ResultStore(folder)`` reads ``folder/results.parquet`` if there is one (a resumed campaign:
``done`` is the run ids it holds), ``add(row)`` keeps a finished run (a second row of the same
run id is ignored: nothing is counted twice), ``flush()`` writes every row to a temporary
file beside it and renames it over the old one, so the file is always a complete campaign
state: a killed campaign loses at most the runs finished since its last flush (at most
``FLUSH_S`` seconds of them), which the next start runs again. A store without rows writes
nothing (no results file without a run in it); a results file without rows and columns (what
an interrupted campaign of an older version left) reads as empty. The columns are the union of
the rows' keys (a metric a run does not have is null there); numbers are float64 or int64,
text is string.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError

RESULTS = "results.parquet"
FLUSH_S = 2.0  # [s] at most this long between writes while runs finish


def _type(values: list[Any]):
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def _cast(v: Any, t) -> Any:
    import pyarrow as pa

    if v is None:
        return None
    if t == pa.float64():
        return float(v)
    if t == pa.string():
        return str(v)
    return v


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a results file (``ConfigError`` with one sentence if it is not one)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise ConfigError(f"{path}: not a readable campaign results file ({exc})") from None
    if table.num_rows == 0 and not table.column_names:
        return []  # left by an interrupted campaign before any run finished
    if "run_id" not in table.column_names:
        raise ConfigError(f"{path}: not a campaign results file (no run_id column)")
    return table.to_pylist()


class ResultStore:
    """Finished runs of one campaign folder (see the module docstring)."""

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / RESULTS
        self.rows: dict[str, dict[str, Any]] = {}
        if self.path.exists():
            for r in read_rows(self.path):
                self.rows[r["run_id"]] = {k: v for k, v in r.items() if v is not None}
        self.loaded = len(self.rows)
        self._dirty = False
        self._last = time.monotonic()

    @property
    def done(self) -> set[str]:
        return set(self.rows)

    def add(self, row: dict[str, Any]) -> bool:
        """Keep a finished run; False when that run was already there."""
        rid = row["run_id"]
        if rid in self.rows:
            return False
        self.rows[rid] = row
        self._dirty = True
        if time.monotonic() - self._last >= FLUSH_S:
            self.flush()
        return True

    def table(self):
        import pyarrow as pa

        rows = list(self.rows.values())
        names: dict[str, None] = {}
        for r in rows:
            names.update(dict.fromkeys(r))
        types = {k: _type([r.get(k) for r in rows]) for k in names}
        cols = {k: pa.array([_cast(r.get(k), t) for r in rows], type=t) for k, t in types.items()}
        return pa.table(cols)

    def flush(self) -> None:
        """Write every row (temporary file, then rename: the old file stays whole until then)."""
        import pyarrow.parquet as pq

        self._last = time.monotonic()
        if not self.rows or (not self._dirty and self.path.exists()):
            return
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            pq.write_table(self.table(), tmp)
            os.replace(tmp, self.path)
        finally:
            tmp.unlink(missing_ok=True)
        self._dirty = False
