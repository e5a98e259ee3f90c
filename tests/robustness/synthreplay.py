"""A ``vecu replay`` folder of any length, written without a replay (for the report's tests).

``replay_folder(folder, rows, input_frames)`` writes estimates.csv with the columns a replay
writes (``tools.replay.columns.header``: t, valid, est_*, one speed reference, segment, q_*,
any other column a number in 0 .. 1) and random values (NaN where a quality is INVALID, a
second segment from the middle on),
summary.json and, with ``input_frames``, an ecu.log of that many input frames per message
of ``replaydata.INPUT_SIGNALS`` (encoded with our input DBC by cantools), as ``vecu replay
--with-inputs`` writes them. ``columns(folder)`` reads the CSV whole (the oracle).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from vecu import dbc
from vecu.ecu.com.codec import load_database
from vecu.tools.replay.columns import header
from vecu.tools.replay.runner import EST_KEYS
from vecu.tools.report.replaydata import INPUT_SIGNALS

REFS = ("speed",)


def replay_folder(folder: Path, rows: int, input_frames: int = 0, seed: int = 0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    head = header(EST_KEYS, REFS)
    n_est = len(EST_KEYS)
    q = rng.choice(3, size=(rows, n_est), p=(0.8, 0.15, 0.05))
    est = rng.normal(0.0, 100.0, (rows, n_est))
    est[q == 2] = np.nan
    cols = {"t": (np.arange(rows) * 0.01, "%.3f"), "valid": ((q[:, 0] == 0).astype(int), "%d"),
            "segment": ((np.arange(rows) >= rows // 2).astype(int), "%d")}  # fmt: skip
    for j, k in enumerate(EST_KEYS):
        cols[f"est_{k}"], cols[f"q_{k}"] = (est[:, j], "%.6g"), (q[:, j], "%d")
    cols["ref_speed"] = (rng.normal(20.0, 2.0, rows), "%.4f")
    other = [h for h in head if h not in cols]  # columns of a newer replay: positive numbers
    cols.update({h: (rng.uniform(0.0, 1.0, rows), "%.4g") for h in other})
    table = np.column_stack([cols[h][0] for h in head])
    np.savetxt(folder / "estimates.csv", table, fmt=[cols[h][1] for h in head], delimiter=",",
               header=",".join(head), comments="")  # fmt: skip
    summary = {"log": "synthetic.log", "cycles": rows, "duration_s": rows * 0.01,
               "mode": "ekf", "params": "cr_vehicle2", "valid_fraction": 0.8}  # fmt: skip
    (folder / "summary.json").write_text(json.dumps(summary))
    if input_frames:
        _ecu_log(folder / "ecu.log", input_frames, rng)
    return folder


def _ecu_log(path: Path, frames: int, rng: np.random.Generator) -> None:
    db = load_database([dbc.path(dbc.INPUTS)])
    lines = []
    for k in range(frames):
        for name, sigs in INPUT_SIGNALS.items():
            msg = db.get_message_by_name(name)
            values = {s.name: 0 for s in msg.signals}
            for s in sigs:
                values[s] = round(float(rng.uniform(0.0, 5.0)), 2)
            data = msg.encode(values, strict=False)
            lines.append(f"({1e9 + k * 0.01:.6f}) vcan0 {msg.frame_id:03X}#{data.hex().upper()} R")
    path.write_text("\n".join(lines) + "\n")


def columns(folder: Path) -> dict[str, np.ndarray]:
    with (folder / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
