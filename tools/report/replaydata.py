"""A ``vecu replay`` folder's data for the report: estimates, quality, references, inputs.

Files read (``vecu replay --out DIR``):
    estimates.csv          t, valid, est_*, ref_*, segment, q_* (``tools.replay.columns``)
    estimates.units.json   the columns' units (else the units of ``tools.replay.columns``)
    summary.json           what was replayed (log, mapping, params, mode, inputs, metrics)
    ecu.log                the ECU's frames; with ``--with-inputs`` also the input frames
                           fed to the ECU, decoded here with our input DBC

There is no ground truth in such a folder (a foreign car's log has none; an own log's truth
was scored by the replay itself: ``summary.json`` metrics). ``is_replay_folder`` tells a
replay folder from a run folder by the CSV's header (a ``segment`` column, no ``true_*``).

Memory is bounded by design, as for a run folder (``rundata``): estimates.csv is read once
in blocks of ``table.BLOCK_ROWS`` rows (``table.csv_blocks``), ecu.log as a stream of frames,
and ``load_replay`` keeps of them only what the report shows: the rows' count and time span,
the cycles of each quality code per estimate (the shares use every cycle) and the curves as
``envelope.Envelope`` bins (a replay of up to 4096 cycles, 41 s, kept sample by sample; a
longer one as the minimum and maximum of each of at most 4096 equal stretches; the quality
drawn as each stretch's worst code, its maximum).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vecu import dbc
from vecu.ecu.com.codec import load_database
from vecu.plant.contract.dbcfile import attribute
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text
from vecu.tools.inspect.logio import line_count, read_log
from vecu.tools.replay.columns import UNITS_NAME
from vecu.tools.report import envelope
from vecu.tools.report.envelope import Envelope
from vecu.tools.report.table import csv_blocks, csv_rows, whole_column

# input signals shown, by message of our input DBC (the frames the replay fed to the ECU)
INPUT_SIGNALS: dict[str, tuple[str, ...]] = {
    "WHEEL_SPEED_FRONT": ("WS_FL", "WS_FR"),
    "WHEEL_SPEED_REAR": ("WS_RL", "WS_RR"),
    "IMU_ACCEL_YAW": ("AX", "AY", "YAW_RATE"),
    "STEERING_ANGLE": ("SWA",),
}
N_CODES = 3  # quality codes counted: 0 VALID, 1 DEGRADED, 2 INVALID
FRAME_BLOCK = 1024  # input frames of a message decoded before they go into its curves


@dataclass
class InputCurve:
    """One input signal of ecu.log: row ``row`` of its message's ``env``."""

    env: Envelope
    row: int
    unit: str

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        return self.env.points(self.row)


@dataclass
class ReplayData:
    rows: int  # ECU cycles (data rows of estimates.csv)
    t_span: tuple[float, float]  # [s] the first and the last row's t (after the log's start)
    keys: list[str]  # estimates (est_<key>), key as runner.EST_KEYS
    refs: list[str]  # the mapping's references (ref_<name>)
    counts: dict[str, np.ndarray]  # key -> cycles of code 0, 1, 2; empty before q_*
    curves: Envelope  # one row per column of ``columns``, one sample per CSV row
    columns: list[str]
    units: dict[str, str]  # column -> unit
    meta: dict = field(default_factory=dict)  # summary.json
    inputs: dict[str, InputCurve] = field(default_factory=dict)  # --with-inputs
    source: str = ""

    @property
    def quality(self) -> list[str]:
        """The estimates with a quality column."""
        return list(self.counts)

    def curve(self, column: str) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) to draw of a column of estimates.csv (``Envelope.points``)."""
        return self.curves.points(self.columns.index(column))

    def worst(self, keys: list[str]) -> np.ndarray:
        """(len(keys), bins) the highest quality code of each bin, clipped to 0 .. 2."""
        rows = [self.curves.bins(self.columns.index(f"q_{k}"))[2] for k in keys]
        return np.clip(np.array(rows), 0, N_CODES - 1).astype(np.int8)


def _header(csv_path: Path) -> list[str]:
    rows = csv_rows(csv_path, 1)
    return rows[0] if rows else []


def is_replay_folder(path: Path) -> bool:
    """A folder holding a ``vecu replay`` estimates.csv (``segment``, no truth columns)."""
    c = path / "estimates.csv"
    if not path.is_dir() or not c.is_file() or (path / "traffic.log").exists():
        return False
    head = _header(c)
    return "segment" in head and "est_vx" in head and not any(h.startswith("true_") for h in head)


def _units(path: Path, head: list[str], ref_units: dict) -> dict[str, str]:
    f = path / UNITS_NAME
    if f.is_file():
        try:
            cols = json.loads(read_text(f, "RUN")).get("columns", {})
            return {k: str(v.get("unit", "")) for k, v in cols.items() if isinstance(v, dict)}
        except (json.JSONDecodeError, AttributeError):
            pass  # a broken sidecar: the units below, as the replay writes them
    from vecu.tools.replay.columns import units_doc
    from vecu.tools.replay.runner import EST_KEYS

    db = load_database([dbc.path(dbc.OUTPUTS)])
    cols = units_doc(EST_KEYS, ref_units, db)["columns"]
    return {k: v["unit"] for k, v in cols.items() if k in head}


class _InputReader:
    """The input frames of ecu.log decoded into one ``Envelope`` per message, in blocks of
    ``FRAME_BLOCK`` frames (memory: the curves and one block, whatever the log's length)."""

    def __init__(self, log: Path, t_first: float) -> None:
        self.log, self.t_first = log, t_first
        self.db = db = load_database([dbc.path(dbc.INPUTS)])
        self.wanted = {db.get_message_by_name(m).frame_id: m for m in INPUT_SIGNALS}
        self.envs = {m: Envelope(len(s), envelope.DEFAULT_BINS) for m, s in INPUT_SIGNALS.items()}
        # per message, per signal: (scale, offset, its invalid raw or None): a sender's "value
        # unknown" is a gap in the curve, not its raw scaled (65535 -> 655.35 rad/s spikes)
        self.scaling = {
            m: [_scaling(db.get_message_by_name(m).get_signal_by_name(s)) for s in sigs]
            for m, sigs in INPUT_SIGNALS.items()
        }
        self.pending: dict[str, tuple[list[float], list[list[float]]]] = {
            m: ([], []) for m in INPUT_SIGNALS
        }

    def read(self, progress: Callable[[float], None] | None = None) -> dict[str, InputCurve]:
        total = line_count(self.log) if progress else None
        frames = read_log(self.log, fast=True)
        t0 = None
        for msg in frames:
            if t0 is None:
                t0 = msg.timestamp  # the ECU's first frame: cycle 0 of the first segment
            name = self.wanted.get(msg.arbitration_id) if not msg.is_extended_id else None
            if name is None:
                continue
            try:
                raw = self.db.decode_message(
                    msg.arbitration_id, msg.data, decode_choices=False, scaling=False
                )
            except Exception:  # a short or odd frame is skipped, not fatal
                continue
            ts, rows = self.pending[name]
            ts.append(msg.timestamp - t0 + self.t_first)
            rows.append(
                [
                    math.nan if raw[s] == inv else raw[s] * scale + offset
                    for s, (scale, offset, inv) in zip(
                        INPUT_SIGNALS[name], self.scaling[name], strict=True
                    )
                ]
            )
            if len(ts) == FRAME_BLOCK:
                self._flush(name)
                if progress and total:
                    progress(min(frames.count / total, 1.0))
        for name in INPUT_SIGNALS:
            self._flush(name)
        return self._curves()

    def _flush(self, name: str) -> None:
        ts, rows = self.pending[name]
        if ts:
            self.envs[name].add(np.array(ts), np.array(rows).T)
            self.pending[name] = ([], [])

    def _curves(self) -> dict[str, InputCurve]:
        out = {}
        for m, sigs in INPUT_SIGNALS.items():
            for j, sig in enumerate(sigs):
                if self.envs[m].samples:  # a frame of the message was decoded
                    unit = self.db.get_message_by_name(m).get_signal_by_name(sig).unit or ""
                    out[sig] = InputCurve(self.envs[m], j, unit)
        return out


def _scaling(sig) -> tuple[float, float, int | None]:
    """(scale, offset, invalid raw or None) of a cantools signal of our input DBC."""
    inv = attribute(sig, "InvalidRaw")
    return float(sig.scale), float(sig.offset), None if inv is None else int(inv)


def _estimates(path: Path, progress: Callable[[float], None] | None) -> tuple[list[str], dict]:
    """One pass over estimates.csv in blocks: what ``ReplayData`` keeps of it."""
    csv = path / "estimates.csv"
    head, blocks = csv_blocks(csv)
    if "t" not in head:
        raise UserError(f"{csv} lacks the column 't'; is it a vecu replay estimates.csv?")
    keys = [h.removeprefix("est_") for h in head if h.startswith("est_")]
    refs = [h.removeprefix("ref_") for h in head if h.startswith("ref_")]
    qkeys = [k for k in keys if f"q_{k}" in head]
    columns = [*(f"est_{k}" for k in keys), *(f"ref_{r}" for r in refs),
               *(f"q_{k}" for k in qkeys)]  # fmt: skip
    col = {name: j for j, name in enumerate(head)}
    take = [col[c] for c in columns]
    curves = Envelope(len(columns), envelope.DEFAULT_BINS)
    counts = {k: np.zeros(N_CODES, dtype=np.int64) for k in qkeys}
    rows, t_span = 0, (0.0, 0.0)
    total = max((line_count(csv) or 1) - 1, 1) if progress else 1
    for first, data in blocks:
        t = data[:, col["t"]]
        for name, lo, hi in (("valid", 0, 1), ("segment", 0, 2**31)):
            if name in col:
                whole_column(csv, name, data[:, col[name]], lo, hi, np.int64, first=first)
        for k in qkeys:  # -1: no quality that cycle
            q = whole_column(csv, f"q_{k}", data[:, col[f"q_{k}"]], -1, 127, first=first)
            counts[k] += np.bincount(q[q >= 0], minlength=N_CODES)[:N_CODES]
        curves.add(t, data[:, take].T)
        t_span = (float(t[0]) if not rows else t_span[0], float(t[-1]))
        rows += t.size
        if progress:
            progress(min(rows / total, 1.0))
    return head, {"rows": rows, "t_span": t_span, "keys": keys, "refs": refs,
                  "counts": counts, "curves": curves, "columns": columns}  # fmt: skip


def load_replay(path: str | Path, progress: Callable[[float], None] | None = None) -> ReplayData:
    """The report's data from a ``vecu replay`` output folder (see the module docstring);
    ``progress(fraction)`` is told how far the reading is (0 .. 1: estimates.csv, then ecu.log)."""
    path = Path(path)
    meta: dict = {}
    if (path / "summary.json").is_file():
        doc = json.loads(read_text(path / "summary.json", "RUN"))
        meta = doc if isinstance(doc, dict) else {}
    part = None if progress is None else (lambda f: progress(0.5 * f))
    head, est = _estimates(path, part)
    log = path / "ecu.log"
    inputs = {}
    if log.is_file():
        part = None if progress is None else (lambda f: progress(0.5 + 0.5 * f))
        inputs = _InputReader(log, est["t_span"][0]).read(part)
    return ReplayData(
        **est,
        units=_units(path, head, meta.get("reference_units") or {}),
        meta=meta,
        inputs=inputs,
        source=str(path),
    )
