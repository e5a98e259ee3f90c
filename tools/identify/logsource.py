"""Source (b) of the identification data: a candump log of our bus with the truth frames.

``vecu run`` writes every frame of its bus in ``traffic.log`` (candump -L): the input frames
(``dbc/vecu_inputs.dbc``) and, unless ``--no-truth``, the plant's truth frames
(``dbc/vecu_truth.dbc``, incl. TRUTH_WHEEL_SPEED, TRUTH_BODY and TRUTH_ROAD_WHEEL_ANGLE that
identification needs). The frames are grouped into the ECU's 10 ms cycles of log time
(``tools.replay.cycles``) and decoded by the same ``CycleDecoder`` as a simulated run, so both
sources give the same table. Any log format python-can reads works (``tools.inspect.logio``).

The log is streamed (one row per cycle in fixed blocks, never the frames); the fits filter
over time, so a gap longer than ``tools.replay.timeline.DEFAULT_MAX_GAP_S``, a jump back
or a timestamp that is not a time is one sentence naming the frame: split the log there
and give both parts to ``--log``. A truncated log is read up to its cut, with a warning
(logged: ``vecu`` shows it on stderr).

Memory is bounded by design: at most ``MAX_LOG_S`` of a log (or ``--duration``, when
shorter) is read, the reading stops there (a warning names the cut); the fits hold every
row they use (filters over time, least squares), so their memory follows the rows read,
never the log's length. ``MAX_LOG_S`` is 10 minutes, twice the longest calibration drive
the README asks for and 5x the longest ``vecu run``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from vecu.plant import truth as T
from vecu.tools.cli.errors import UserError
from vecu.tools.identify.table import CYCLE_S, N_MEAS, CycleDecoder, RunTable
from vecu.tools.inspect.logio import read_log
from vecu.tools.replay.cycles import RowBlocks, continuous_cycles

log = logging.getLogger(__name__)
MAX_LOG_S = 600.0  # [s] of a log read for identification (the rest is left, with a warning)
NEEDS_CONTINUOUS = (
    "identification needs continuous recordings: split the log there and give both parts to --log"
)


def read_log_table(path: str | Path, duration: float | None = None) -> RunTable:
    """The table of the first ``duration`` seconds of one log (at most ``MAX_LOG_S``; the
    log is not read further); ``UserError`` for a log without our inputs or the truth."""
    path = Path(path)
    limit_s = MAX_LOG_S if duration is None else min(float(duration), MAX_LOG_S)
    last = max(round(limit_s / CYCLE_S), 0)  # the last cycle read (as RunTable.cut keeps)
    frames = read_log(path)
    dec = CycleDecoder()
    rows = RowBlocks(1 + N_MEAS + T.N_TRUTH)
    cycles = continuous_cycles(frames, f"the log {path}", NEEDS_CONTINUOUS)
    # warnings are said once the log is found usable: a log refused says one sentence only
    warnings: list[tuple] = []
    for k, t_ns, group in cycles:
        if k > last:
            if duration is None or duration > MAX_LOG_S:
                warnings.append(("the log %s is longer than %g s: identification reads its "
                                 "first %g s (cycles 0 to %d); cut it or give --duration", path,
                                 MAX_LOG_S, MAX_LOG_S, last))  # fmt: skip
            break
        for msg in group:
            dec.take(msg)
        m, tr = dec.row()
        rows.append(t_ns * 1e-9, m, tr)
    cycles.close()
    frames.close()
    if not len(rows):
        raise UserError(f"the log {path} holds no CAN frames")
    cut = frames.truncated()
    if cut:
        warnings.append(("the log %s is truncated (%s): read up to its cut", path, cut))
    if not dec.saw_inputs:
        raise UserError(f"the log {path} has no input frames of vecu_inputs.dbc; not our bus")
    missing = dec.missing_truth()
    if len(missing) == len(dec._truth_ids):
        raise UserError(
            f"the log {path} has no truth frames (TRUTH_*); record it with vecu run (truth on)"
        )
    if missing:
        raise UserError(
            f"the log {path} lacks the truth frames {', '.join(missing)} that identification "
            "needs; record it again with this version of vecu run"
        )
    for w in warnings:
        log.warning(*w)
    a = rows.array()
    parts = (0, slice(1, 1 + N_MEAS), slice(1 + N_MEAS, None))
    t, meas, truth = (np.ascontiguousarray(a[:, s]) for s in parts)
    table = RunTable(path.stem, t, meas, truth, f"log: {path}")
    return table.trimmed()
