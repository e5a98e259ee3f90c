"""A run's time series for the report, from a ``vecu run`` folder or from a log with truth frames.

Rows i = 0..n-1 follow the ECU's cycles: ``t[i]`` is the cycle time t_i [s], ``est`` what the
ECU sent at t_i (its estimate for t_i + 10 ms, NaN where sent invalid) and ``truth`` the plant
at t_(i+1) (``tools.embedded.ALIGN_CYCLES``), keys as ``tools.embedded.ESTIMATES`` plus
``yaw`` (unwrapped). ``valid[i]`` is 1 where the dependent estimates were valid.
``swa[i]`` and ``ws[i]`` are the steering-wheel angle [rad] and the four wheel speeds [rad/s]
the sensors sent at t_i (input frames of the log), for the open-loop model.

Sources:
    folder   estimates.csv (t, valid, est_*, true_*) + traffic.log (the input frames) +
             summary.json (scenario, params) when present
    log      a candump log of our bus with truth frames: estimates from the ECU's frames,
             truth from the TRUTH_* frames, valid where VX was sent valid

The log is read as a stream (``tools.replay.cycles``): one row per cycle in fixed blocks,
never the frames themselves; a gap, a jump back or a timestamp that is not a time is one
sentence naming the frame (the report draws one continuous run; ``vecu replay`` splits a
log into segments, and its folder has a report of its own).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import dbc
from ecu.com.codec import Codec
from tools.embedded import ALIGN_CYCLES, ESTIMATES
from tools.errors import UserError
from tools.inspect.logio import read_log
from tools.replay.cycles import RowBlocks, continuous_cycles

KEYS = (*ESTIMATES, "yaw")
NEEDS_CONTINUOUS = (
    "the report draws one continuous run: cut the log there, or replay it (vecu replay "
    "splits it into segments) and report the replay folder"
)
WHEELS = ("FL", "FR", "RL", "RR")
# truth key -> (truth message, signal): the truth DBC mirrors the estimates' (EST_* -> TRUTH_*)
TRUTH_SIGNALS = {
    k: ("TRUTH_" + msg.removeprefix("EST_"), sig) for k, (msg, sig) in ESTIMATES.items()
}


@dataclass
class RunData:
    t: np.ndarray
    valid: np.ndarray
    est: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    swa: np.ndarray
    ws: np.ndarray  # (n, 4)
    meta: dict = field(default_factory=dict)
    source: str = ""


def _log_series(path: Path) -> dict[str, np.ndarray]:
    """Per-cycle held values of inputs, outputs and truth decoded from a log of our bus."""
    codec = Codec.from_dbc(dbc.all_paths(), require_cycle_time=False)
    cols: dict[str, tuple[int, str]] = {"swa": (codec.signal_slot("STEERING_ANGLE", "SWA"), "in")}
    for k, w in enumerate(WHEELS):
        msg = "WHEEL_SPEED_FRONT" if k < 2 else "WHEEL_SPEED_REAR"
        cols[f"ws_{w}"] = (codec.signal_slot(msg, f"WS_{w}"), "in")
    for key, (msg, sig) in ESTIMATES.items():
        cols[f"est_{key}"] = (codec.signal_slot(msg, sig), "est")
    for key, (msg, sig) in TRUTH_SIGNALS.items():
        cols[f"true_{key}"] = (codec.signal_slot(msg, sig), "truth")
    extra = {
        "est_yaw_angle": ("EST_VEHICLE_ANGLES", "YAW_ANGLE"),
        "est_yaw_turns": ("EST_VEHICLE_ANGLES", "YAW_TURNS"),
        "true_yaw_angle": ("TRUTH_VEHICLE_ANGLES", "YAW_ANGLE"),
        "true_yaw_turns": ("TRUTH_VEHICLE_ANGLES", "YAW_TURNS"),
    }
    for key, (msg, sig) in extra.items():
        cols[key] = (codec.signal_slot(msg, sig), "x")
    codec.values[:] = np.nan
    slots = np.array([s for s, _ in cols.values()])
    rows = RowBlocks(1 + slots.size)
    seen = np.zeros(len(codec.message_names), dtype=bool)
    cycles = continuous_cycles(read_log(path), f"the log {path}", NEEDS_CONTINUOUS)
    for _k, t_ns, group in cycles:
        for msg in group:
            mi = codec.index_of_id(msg.arbitration_id) if not msg.is_extended_id else -1
            if mi >= 0:
                codec.decode(mi, np.frombuffer(bytearray(msg.data), dtype=np.uint8), t_ns)
                seen[mi] = True
        rows.append(t_ns * 1e-9, codec.values[slots])
    if not len(rows):
        raise UserError(f"the log {path} holds no CAN frames")
    if not seen[codec.message_index("STEERING_ANGLE")]:
        raise UserError(f"the log {path} has no STEERING_ANGLE frames; it is not a log of our bus")
    table = rows.array()
    out = {"t": table[:, 0]}
    for j, key in enumerate(cols):
        out[key] = table[:, j + 1]
    for side in ("est", "true"):
        out[f"{side}_yaw"] = out[f"{side}_yaw_angle"] + 2.0 * math.pi * out[f"{side}_yaw_turns"]
    return out


MAX_CELL = 1e12  # largest magnitude of a run table's value (times from 1e9 s, forces in N)


def csv_rows(path: Path, limit: int | None = None) -> list[list[str]]:
    """The rows of a CSV file of a run folder (the first ``limit``); ``UserError`` (one
    sentence) for text that is not UTF-8 (past the start ``check_input`` looked at) or not
    CSV (a field beyond the csv module's limit: a line of megabytes)."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            return list(itertools.islice(csv.reader(f), limit))
    except UnicodeDecodeError as exc:
        raise UserError(f"RUN: {str(path)!r} is not UTF-8 text (byte {exc.start} of a "
                        "line); save it as UTF-8") from None  # fmt: skip
    except csv.Error as exc:
        raise UserError(f"RUN: {str(path)!r} is not a CSV table ({exc})") from None


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    """A CSV of numbers with a header row (estimates.csv of a run or a replay): the header
    and the rows; ``UserError`` (one sentence) for no rows, a cell that is not a number or
    is beyond ``MAX_CELL`` (infinite), a row of another length."""
    rows = csv_rows(path)
    if len(rows) < 2:
        raise UserError(f"RUN: {str(path)!r} holds no rows")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=np.float64)
    except ValueError:
        raise UserError(f"RUN: {str(path)!r} has a cell that is not a number") from None
    if data.ndim != 2 or data.shape[1] != len(rows[0]):
        raise UserError(f"RUN: {str(path)!r} has rows of another length than its header")
    big = np.abs(data) > MAX_CELL  # NaN (an invalid estimate) is kept; no vecu value is this
    if big.any():  # large (squares in the metrics would overflow)
        i, j = (int(k[0]) for k in np.nonzero(big))
        raise UserError(f"RUN: {str(path)!r}: {rows[0][j]} is {data[i, j]:g} in data row "
                        f"{i + 1}, beyond +-{MAX_CELL:g}; is it a vecu run's table?")  # fmt: skip
    return rows[0], data


def whole_column(
    path: Path, name: str, values: np.ndarray, lo: int, hi: int, dtype=np.int8
) -> np.ndarray:
    """The column ``name`` of a run's CSV as integers ``lo`` .. ``hi`` (a flag, a code, a
    segment); ``UserError`` naming the first row that holds anything else (NaN, 1e308, 0.5)."""
    ok = np.isfinite(values) & (values >= lo) & (values <= hi) & (values == np.floor(values))
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise UserError(f"RUN: {str(path)!r}: {name} is {values[i]:g} in data row {i + 1}; "
                        f"it must be an integer {lo} .. {hi}")  # fmt: skip
    return values.astype(dtype)


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    head, data = read_table(path)
    need = ["t", "valid", *[f"{p}_{k}" for p in ("est", "true") for k in KEYS]]
    missing = [c for c in need if c not in head]
    if missing:
        raise UserError(f"{path} lacks the column {missing[0]!r}; is it a vecu run estimates.csv?")
    return {name: data[:, j] for j, name in enumerate(head)}


def check_run_folder(path: Path) -> None:
    """``UserError`` (one sentence) unless ``path`` holds a run's estimates.csv and traffic.log."""
    for p in (path / "estimates.csv", path / "traffic.log"):
        if not p.is_file():
            raise UserError(
                f"{path} is not a vecu run folder (estimates.csv, traffic.log) nor a vecu "
                f"replay folder (estimates.csv of vecu replay, summary.json): {p.name} "
                "is missing"
            )


def load_run(path: str | Path) -> RunData:
    """The report's data from a run folder or a log file (see the module docstring)."""
    path = Path(path)
    if path.is_dir():
        csv_path, log_path = path / "estimates.csv", path / "traffic.log"
        check_run_folder(path)
        c = _read_csv(csv_path)
        series = _log_series(log_path)
        meta = {}
        if (path / "summary.json").is_file():
            meta = json.loads((path / "summary.json").read_text())
        n = c["t"].size
        idx = np.clip(np.searchsorted(series["t"], c["t"] - 1e-6), 0, series["t"].size - 1)
        return RunData(
            t=c["t"],
            valid=whole_column(csv_path, "valid", c["valid"], 0, 1),
            est={k: c[f"est_{k}"] for k in KEYS},
            truth={k: c[f"true_{k}"] for k in KEYS},
            swa=series["swa"][idx][:n],
            ws=np.stack([series[f"ws_{w}"][idx] for w in WHEELS], axis=1)[:n],
            meta=meta,
            source=str(path),
        )
    if not path.exists():
        raise UserError(f"{path} does not exist; give a vecu run folder or a log with truth frames")
    s = _log_series(path)
    if np.isnan(s["true_vx"]).all():
        raise UserError(f"the log {path} has no truth frames (TRUTH_*); run with truth on")
    a = ALIGN_CYCLES
    m = s["t"].size - a
    est = {k: s[f"est_{k}"][:m] for k in KEYS}
    return RunData(
        t=s["t"][:m],
        valid=np.isfinite(est["vx"]).astype(np.int8),
        est=est,
        truth={k: s[f"true_{k}"][a : a + m] for k in KEYS},
        swa=s["swa"][:m],
        ws=np.stack([s[f"ws_{w}"][:m] for w in WHEELS], axis=1),
        meta={},
        source=str(path),
    )
