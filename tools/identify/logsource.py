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
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from plant import truth as T
from tools.errors import UserError
from tools.identify.table import N_MEAS, CycleDecoder, RunTable
from tools.inspect.logio import read_log
from tools.replay.cycles import RowBlocks, continuous_cycles

log = logging.getLogger(__name__)
NEEDS_CONTINUOUS = (
    "identification needs continuous recordings: split the log there and give both parts to --log"
)


def read_log_table(path: str | Path) -> RunTable:
    """The table of one log (``UserError`` for a log without our inputs or the truth)."""
    path = Path(path)
    frames = read_log(path)
    dec = CycleDecoder()
    rows = RowBlocks(1 + N_MEAS + T.N_TRUTH)
    for _k, t_ns, group in continuous_cycles(frames, f"the log {path}", NEEDS_CONTINUOUS):
        for msg in group:
            dec.take(msg)
        m, tr = dec.row()
        rows.append(t_ns * 1e-9, m, tr)
    if not len(rows):
        raise UserError(f"the log {path} holds no CAN frames")
    cut = frames.truncated()
    if cut:
        log.warning("the log %s is truncated (%s): read up to its cut", path, cut)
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
    a = rows.array()
    parts = (0, slice(1, 1 + N_MEAS), slice(1 + N_MEAS, None))
    t, meas, truth = (np.ascontiguousarray(a[:, s]) for s in parts)
    table = RunTable(path.stem, t, meas, truth, f"log: {path}")
    return table.trimmed()
