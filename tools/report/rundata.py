"""A run's time series for the report, from a ``vecu run`` folder or from a log with truth frames.

Rows i = 0..n-1 follow the ECU's cycles: ``t[i]`` is the cycle time t_i [s], ``est`` what the
ECU sent at t_i (its estimate for t_i + 10 ms, NaN where sent invalid) and ``truth`` the plant
at t_(i+1) (``tools.rig.embedded.ALIGN_CYCLES``), keys as ``tools.rig.embedded.ESTIMATES`` plus
``yaw`` (unwrapped). ``valid[i]`` is 1 where the dependent estimates were valid.
``swa[i]`` and ``ws[i]`` are the steering-wheel angle [rad] and the four wheel speeds [rad/s]
the sensors sent at t_i (input frames of the log), for the open-loop model.

Sources:
    folder   estimates.csv (t, valid, est_*, true_*) + traffic.log (the input frames) +
             summary.json (scenario, params) when present
    log      a candump log of our bus with truth frames: estimates from the ECU's frames,
             truth from the TRUTH_* frames, valid where VX was sent valid

Memory is bounded by design: ``stream_run`` gives the run as ``RunData`` blocks of at most
``table.BLOCK_ROWS`` rows (41 s), read as they are needed. The log is read as a stream of
cycles (``tools.replay.cycles``, never the frames kept), the CSV in blocks of rows
(``table.csv_blocks``), the two joined by time with a window of one block; the report keeps
no whole-run array (its figures: ``figures.Traces``, its metrics: ``score.Scorer``). A gap,
a jump back or a timestamp that is not a time is one sentence naming the frame (the report
draws one continuous run; ``vecu replay`` splits a log into segments, and its folder has a
report of its own). ``load_run`` joins the blocks (a short run, for tests).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text
from vecu.tools.inspect.logio import line_count, read_log
from vecu.tools.replay.cycles import continuous_cycles
from vecu.tools.report import table
from vecu.tools.report.table import MAX_CELL, csv_blocks, csv_rows, read_table, whole_column
from vecu.tools.rig.embedded import ALIGN_CYCLES, ESTIMATES

__all__ = ["MAX_CELL", "RunData", "csv_rows", "read_table", "stream_run", "whole_column"]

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


LogColumns = dict[str, np.ndarray]


class _LogRows:
    """A log of our bus decoded into one row of held values per cycle, in blocks (dicts of
    columns: ``t`` [s] and the columns of ``_columns``); after the last block ``check()``
    says whether it was a log of our bus at all."""

    def __init__(self, path: Path, rows: int | None = None) -> None:
        self.path, self.rows = path, rows or table.BLOCK_ROWS
        self.codec = codec = Codec.from_dbc(dbc.all_paths(), require_cycle_time=False)
        self.cols = _columns(codec)
        self.slots = np.array(list(self.cols.values()))
        self.frames = read_log(path)
        self.cycles = 0
        self.truth_seen = False
        self._seen = np.zeros(len(codec.message_names), dtype=bool)

    def __iter__(self) -> Iterator[LogColumns]:
        codec, slots = self.codec, self.slots
        codec.values[:] = np.nan
        buf = np.empty((self.rows, 1 + slots.size))
        n = 0
        cycles = continuous_cycles(self.frames, f"the log {self.path}", NEEDS_CONTINUOUS)
        for _k, t_ns, group in cycles:
            for msg in group:
                mi = codec.index_of_id(msg.arbitration_id) if not msg.is_extended_id else -1
                if mi >= 0:
                    codec.decode(mi, np.frombuffer(bytearray(msg.data), dtype=np.uint8), t_ns)
                    self._seen[mi] = True
            buf[n, 0] = t_ns * 1e-9
            buf[n, 1:] = codec.values[slots]
            n += 1
            if n == self.rows:
                yield self._block(buf, n)
                n = 0
        if n:
            yield self._block(buf, n)
        self.check()

    def _block(self, buf: np.ndarray, n: int) -> LogColumns:
        self.cycles += n
        out = {"t": buf[:n, 0].copy()}
        for j, key in enumerate(self.cols):
            out[key] = buf[:n, j + 1].copy()
        for side in ("est", "true"):
            out[f"{side}_yaw"] = out[f"{side}_yaw_angle"] + 2.0 * math.pi * out[f"{side}_yaw_turns"]
        self.truth_seen = self.truth_seen or bool(np.isfinite(out["true_vx"]).any())
        return out

    def check(self) -> None:
        if not self.cycles:
            raise UserError(f"the log {self.path} holds no CAN frames")
        if not self._seen[self.codec.message_index("STEERING_ANGLE")]:
            raise UserError(
                f"the log {self.path} has no STEERING_ANGLE frames; it is not a log of our bus"
            )

    def done_fraction(self, total: int | None) -> float:
        return min(self.frames.count / total, 1.0) if total else 0.0


def _columns(codec: Codec) -> dict[str, int]:
    """Column name -> codec slot of every value the report reads from a log of our bus."""
    cols: dict[str, int] = {"swa": codec.signal_slot("STEERING_ANGLE", "SWA")}
    for k, w in enumerate(WHEELS):
        msg = "WHEEL_SPEED_FRONT" if k < 2 else "WHEEL_SPEED_REAR"
        cols[f"ws_{w}"] = codec.signal_slot(msg, f"WS_{w}")
    for key, (msg, sig) in ESTIMATES.items():
        cols[f"est_{key}"] = codec.signal_slot(msg, sig)
    for key, (msg, sig) in TRUTH_SIGNALS.items():
        cols[f"true_{key}"] = codec.signal_slot(msg, sig)
    extra = {
        "est_yaw_angle": ("EST_VEHICLE_ANGLES", "YAW_ANGLE"),
        "est_yaw_turns": ("EST_VEHICLE_ANGLES", "YAW_TURNS"),
        "true_yaw_angle": ("TRUTH_VEHICLE_ANGLES", "YAW_ANGLE"),
        "true_yaw_turns": ("TRUTH_VEHICLE_ANGLES", "YAW_TURNS"),
    }
    for key, (msg, sig) in extra.items():
        cols[key] = codec.signal_slot(msg, sig)
    return cols


def _read_csv(path: Path) -> tuple[list[str], Iterator[tuple[int, np.ndarray]]]:
    head, blocks = csv_blocks(path)
    need = ["t", "valid", *[f"{p}_{k}" for p in ("est", "true") for k in KEYS]]
    missing = [c for c in need if c not in head]
    if missing:
        raise UserError(f"{path} lacks the column {missing[0]!r}; is it a vecu run estimates.csv?")
    return head, blocks


def check_run_folder(path: Path) -> None:
    """``UserError`` (one sentence) unless ``path`` holds a run's estimates.csv and traffic.log."""
    for p in (path / "estimates.csv", path / "traffic.log"):
        if not p.is_file():
            raise UserError(
                f"{path} is not a vecu run folder (estimates.csv, traffic.log) nor a vecu "
                f"replay folder (estimates.csv of vecu replay, summary.json): {p.name} "
                "is missing"
            )


class RunStream:
    """The report's data of a run folder or a log (module docstring) as ``RunData`` blocks:
    iterate once; ``meta`` (summary.json), ``rows`` (given so far), ``fraction()`` (of the
    log read, for a progress bar)."""

    def __init__(self, path: str | Path) -> None:
        self.path = path = Path(path)
        self.meta: dict = {}
        self.rows = 0
        if path.is_dir():
            check_run_folder(path)
            self._csv = path / "estimates.csv"
            self._head, self._csv_blocks = _read_csv(self._csv)
            self._log = _LogRows(path / "traffic.log")
            if (path / "summary.json").is_file():
                doc = json.loads(read_text(path / "summary.json", "RUN"))
                self.meta = doc if isinstance(doc, dict) else {}
        elif not path.exists():
            raise UserError(
                f"{path} does not exist; give a vecu run folder or a log with truth frames"
            )
        else:
            self._csv = None
            self._log = _LogRows(path)
        self._total = line_count(self._log.path)

    def fraction(self) -> float:
        return self._log.done_fraction(self._total)

    def __iter__(self) -> Iterator[RunData]:
        blocks = self._folder() if self._csv is not None else self._logged()
        for b in blocks:
            self.rows += b.t.size
            yield b

    def _logged(self) -> Iterator[RunData]:
        """Rows of a log: the estimates of cycle i beside the truth of cycle i + a."""
        a = ALIGN_CYCLES
        carry: LogColumns | None = None
        for block in self._log:
            s = block
            if carry is not None:
                s = {k: np.concatenate([carry[k], v]) for k, v in block.items()}
            m = s["t"].size - a
            carry = {k: v[max(m, 0) :] for k, v in s.items()}
            if m <= 0:
                continue
            est = {k: s[f"est_{k}"][:m] for k in KEYS}
            yield RunData(
                t=s["t"][:m],
                valid=np.isfinite(est["vx"]).astype(np.int8),
                est=est,
                truth={k: s[f"true_{k}"][a : a + m] for k in KEYS},
                swa=s["swa"][:m],
                ws=np.stack([s[f"ws_{w}"][:m] for w in WHEELS], axis=1),
                source=str(self.path),
            )
        if not self._log.truth_seen:
            raise UserError(f"the log {self.path} has no truth frames (TRUTH_*); run with truth on")

    def _folder(self) -> Iterator[RunData]:
        """Rows of estimates.csv, each with the input frames of the log's cycle at its time."""
        col = {name: j for j, name in enumerate(self._head)}
        log = iter(self._log)
        bt, bswa, bws = np.empty(0), np.empty(0), np.empty((0, 4))
        ended = False
        for first, data in self._csv_blocks:
            ct = data[:, col["t"]]
            want = ct - 1e-6
            while not ended and (bt.size == 0 or bt[-1] < want.max()):
                nxt = next(log, None)
                if nxt is None:
                    ended = True
                    break
                bt = np.concatenate([bt, nxt["t"]])
                bswa = np.concatenate([bswa, nxt["swa"]])
                bws = np.concatenate([bws, np.stack([nxt[f"ws_{w}"] for w in WHEELS], 1)])
                drop = min(int(np.searchsorted(bt, want.min())), bt.size - 1)
                bt, bswa, bws = bt[drop:], bswa[drop:], bws[drop:]
            if bt.size == 0:
                raise UserError(f"the log {self._log.path} holds no CAN frames")
            idx = np.clip(np.searchsorted(bt, want), 0, bt.size - 1)
            yield RunData(
                t=ct,
                valid=whole_column(self._csv, "valid", data[:, col["valid"]], 0, 1, first=first),
                est={k: data[:, col[f"est_{k}"]] for k in KEYS},
                truth={k: data[:, col[f"true_{k}"]] for k in KEYS},
                swa=bswa[idx],
                ws=bws[idx],
                meta=self.meta,
                source=str(self.path),
            )
            keep = min(int(idx.max()), bt.size - 1)
            bt, bswa, bws = bt[keep:], bswa[keep:], bws[keep:]
        for _ in log:  # the rest of the log: its frames checked as a report of the log would
            pass


def stream_run(path: str | Path) -> RunStream:
    """The report's data of ``path`` as blocks (``RunStream``)."""
    return RunStream(path)


def load_run(path: str | Path) -> RunData:
    """The report's data of a run folder or a log file, whole (a short run; the report
    itself streams it: ``stream_run``)."""
    stream = stream_run(path)
    blocks = list(stream)
    if not blocks:
        raise UserError(f"{path} holds no rows to report")
    return RunData(
        t=np.concatenate([b.t for b in blocks]),
        valid=np.concatenate([b.valid for b in blocks]),
        est={k: np.concatenate([b.est[k] for b in blocks]) for k in KEYS},
        truth={k: np.concatenate([b.truth[k] for b in blocks]) for k in KEYS},
        swa=np.concatenate([b.swa for b in blocks]),
        ws=np.concatenate([b.ws for b in blocks]),
        meta=stream.meta,
        source=str(path),
    )
