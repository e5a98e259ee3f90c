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
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import dbc
from ecu.com.codec import load_database
from tools.fileio import read_text
from tools.inspect.logio import read_log
from tools.replay.columns import UNITS_NAME
from tools.report.table import csv_rows, read_table, whole_column

# input signals shown, by message of our input DBC (the frames the replay fed to the ECU)
INPUT_SIGNALS: dict[str, tuple[str, ...]] = {
    "WHEEL_SPEED_FRONT": ("WS_FL", "WS_FR"),
    "WHEEL_SPEED_REAR": ("WS_RL", "WS_RR"),
    "IMU_ACCEL_YAW": ("AX", "AY", "YAW_RATE"),
    "STEERING_ANGLE": ("SWA",),
}


@dataclass
class ReplayData:
    t: np.ndarray  # [s] after the log's first frame
    valid: np.ndarray
    segment: np.ndarray
    est: dict[str, np.ndarray]  # key as runner.EST_KEYS
    quality: dict[str, np.ndarray]  # same keys; empty for a folder written before q_*
    refs: dict[str, np.ndarray]
    units: dict[str, str]  # column -> unit
    meta: dict = field(default_factory=dict)  # summary.json
    # input signal -> (t [s], value, unit), from ecu.log's input frames (--with-inputs)
    inputs: dict[str, tuple[np.ndarray, np.ndarray, str]] = field(default_factory=dict)
    source: str = ""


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
    from tools.replay.columns import units_doc
    from tools.replay.runner import EST_KEYS

    db = load_database([dbc.path(dbc.OUTPUTS)])
    cols = units_doc(EST_KEYS, ref_units, db)["columns"]
    return {k: v["unit"] for k, v in cols.items() if k in head}


def _inputs(log: Path, t_first: float) -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
    """The input frames in the ECU's log (``--with-inputs``), decoded; {} if there are none."""
    if not log.is_file():
        return {}
    db = load_database([dbc.path(dbc.INPUTS)])
    wanted = {db.get_message_by_name(m).frame_id: m for m in INPUT_SIGNALS}
    series: dict[str, tuple[list[float], list[float]]] = {}
    t0 = None
    for msg in read_log(log):
        if t0 is None:
            t0 = msg.timestamp  # the ECU's first frame: cycle 0 of the first segment
        name = wanted.get(msg.arbitration_id) if not msg.is_extended_id else None
        if name is None:
            continue
        try:
            values = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
        except Exception:  # a short or odd frame is skipped, not fatal
            continue
        for sig in INPUT_SIGNALS[name]:
            ts, vs = series.setdefault(sig, ([], []))
            ts.append(msg.timestamp - t0 + t_first)
            vs.append(float(values[sig]))
    out = {}
    for m, sigs in INPUT_SIGNALS.items():
        for sig in sigs:
            if sig in series:
                unit = db.get_message_by_name(m).get_signal_by_name(sig).unit or ""
                out[sig] = (np.array(series[sig][0]), np.array(series[sig][1]), unit)
    return out


def load_replay(path: str | Path) -> ReplayData:
    """The report's data from a ``vecu replay`` output folder (see the module docstring)."""
    path = Path(path)
    head, data = read_table(path / "estimates.csv")
    col = {name: data[:, j] for j, name in enumerate(head)}
    meta: dict = {}
    if (path / "summary.json").is_file():
        doc = json.loads(read_text(path / "summary.json", "RUN"))
        meta = doc if isinstance(doc, dict) else {}
    keys = [h.removeprefix("est_") for h in head if h.startswith("est_")]
    t = col["t"]
    csv = path / "estimates.csv"

    def whole(name: str, lo: int, hi: int, dtype=np.int8) -> np.ndarray:
        return whole_column(csv, name, col.get(name, np.zeros(t.size)), lo, hi, dtype)

    return ReplayData(
        t=t,
        valid=whole("valid", 0, 1),
        segment=whole("segment", 0, 2**31, np.int64),
        est={k: col[f"est_{k}"] for k in keys},
        quality={k: whole(f"q_{k}", -1, 127) for k in keys if f"q_{k}" in col},  # -1: none
        refs={h.removeprefix("ref_"): col[h] for h in head if h.startswith("ref_")},
        units=_units(path, head, meta.get("reference_units") or {}),
        meta=meta,
        inputs=_inputs(path / "ecu.log", float(t[0]) if t.size else 0.0),
        source=str(path),
    )
