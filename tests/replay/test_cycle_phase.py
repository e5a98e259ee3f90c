"""Replay's ECU cycles placed between the senders' bursts (``tools.replay.phase``).

Guards: frames of one instant that other senders put on the bus a few ms after the wheel
speeds (their own phase) meet the wheel speeds in one cycle, so the replay of such a log
gives the estimates of the log with every frame at the wheel speeds' instant; the boundary
is the middle of the largest gap between the streams' phases, per segment from its own
first frame; ``--cycles-from-first-frame`` keeps the old grouping (and shows what it costs).
"""

from __future__ import annotations

import csv
import json
import random

import can
import numpy as np
import pytest

from vecu.tools.cli import main
from vecu.tools.replay.phase import CyclePhase, P, describe, phase_of

MS = 1_000_000  # [ns]
IMU, SAS = 0x0B0, 0x0C0  # IMU_ACCEL_YAW, STEERING_ANGLE of dbc/vecu_inputs.dbc
KEYS = [((0x0A0, False), "WS_F"), ((0x0A1, False), "WS_R"), ((IMU, False), "IMU")]


def _frames(phases_ms: dict[int, float], n: int = 50, t0: float = 1000.0, jitter_ms=0.0):
    rng = random.Random(1)
    out = []
    for k in range(n):
        for fid, ph in phases_ms.items():
            t = t0 + k * 0.01 + (ph + rng.uniform(-jitter_ms, jitter_ms)) * 1e-3
            out.append(
                can.Message(timestamp=t, arbitration_id=fid, is_extended_id=False, data=bytes(8))
            )
    return sorted(out, key=lambda m: m.timestamp)


def test_the_boundary_is_in_the_largest_gap_between_the_senders():
    cp = phase_of(_frames({0x0A0: 0.0, 0x0A1: 0.3, IMU: 2.0}, jitter_ms=0.2), KEYS)
    assert cp.boundary_ns is not None
    # phases 0, 0.3, 2.0 ms: the largest gap runs from 2.0 to 10 ms, its middle at 6 ms
    assert abs(cp.boundary_ns - 6 * MS) < 0.3 * MS
    assert describe(cp).startswith("ECU cycles placed between the senders' bursts: WS_F +0.0")
    # a burst that wraps around the 10 ms: IMU at 9.5, the wheels 1.5 ms after it
    wrap = phase_of(_frames({0x0A0: 1.0, 0x0A1: 1.0, IMU: 9.5}), KEYS)
    assert abs(wrap.boundary_ns - 5.25 * MS) < 0.1 * MS
    assert "IMU +0.0, WS_F +1.5, WS_R +1.5" in describe(wrap)


def test_a_stream_without_a_steady_phase_is_left_out():
    frames = _frames({0x0A0: 0.0, 0x0A1: 0.0})
    rng = random.Random(2)  # an IMU at random instants: no burst to keep whole
    frames += [
        can.Message(
            timestamp=1000.0 + rng.uniform(0, 0.5),
            arbitration_id=IMU,
            is_extended_id=False,
            data=bytes(8),
        )
        for _ in range(50)
    ]
    cp = phase_of(sorted(frames, key=lambda m: m.timestamp), KEYS)
    assert cp.unsteady == ("IMU",) and set(cp.phases_ns) == {"WS_F", "WS_R"}
    assert abs(cp.boundary_ns - 5 * MS) < 0.1 * MS
    assert phase_of([], KEYS).boundary_ns is None


def test_each_segment_finds_the_boundary_from_its_own_first_frame():
    cp = CyclePhase(6 * MS)
    assert cp.offset_ns(1000.0) == 6 * MS  # a segment starting on a wheel frame (phase 0)
    assert cp.offset_ns(1000.002) == 4 * MS  # one starting on the IMU's frame, 2 ms later
    assert cp.offset_ns(1000.0075) == (6 * MS - 7.5 * MS) % P
    assert CyclePhase(None).offset_ns(1000.0042) == 0


def _shift(src, dst, ids, ms: float, jitter_ms: float = 0.0) -> None:
    rng = random.Random(0)
    msgs = []
    for m in can.LogReader(str(src)):
        if m.arbitration_id in ids:
            m.timestamp += (ms + rng.uniform(-jitter_ms, jitter_ms)) * 1e-3
        msgs.append(m)
    msgs.sort(key=lambda m: m.timestamp)
    with can.Logger(str(dst)) as w:
        for m in msgs:
            w.on_message_received(m)


def _replay(log, out, *extra) -> tuple[dict, np.ndarray]:
    assert main(["replay", str(log), "--out", str(out), *extra]) == 0
    doc = json.loads((out / "summary.json").read_text())
    with (out / "estimates.csv").open() as f:
        rows = list(csv.reader(f))
    return doc, np.array(rows[1:], dtype=float)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("phase-run")
    rc = main(["run", "--scenario", "sine_with_dwell", "--duration", "3.0", "--out",
               str(out / "run"), "--no-report", "--no-progress"])  # fmt: skip
    assert rc == 0
    return out / "run" / "traffic.log"


def test_other_senders_a_few_ms_late_replay_as_if_on_time(run_log, tmp_path, capsys):
    """The IMU and the steering 2 ms (+- 0.4 ms) after the wheel speeds, multi-body plant,
    ekf: the same estimates as the log with all frames at once; from the first frame (the
    old grouping) they reached the ECU a cycle late and the yaw angle went off."""
    late = tmp_path / "late.log"
    _shift(run_log, late, {IMU, SAS}, 2.0, 0.4)
    doc0, est0 = _replay(run_log, tmp_path / "r0")
    doc1, est1 = _replay(late, tmp_path / "r1")
    out = capsys.readouterr().out
    assert "ECU cycles placed between the senders' bursts" in out
    ph = doc1["cycle_phase"]["stream_phases_ms"]
    assert abs(ph["IMU_ACCEL_YAW"] - 2.0) < 0.1 and abs(ph["STEERING_ANGLE"] - 2.0) < 0.1
    assert ph["WHEEL_SPEED_FRONT"] == ph["WHEEL_SPEED_REAR"] == 0.0
    assert est0.shape == est1.shape and np.array_equal(est0, est1, equal_nan=True)
    doc2, est2 = _replay(late, tmp_path / "r2", "--cycles-from-first-frame")
    assert "ECU cycles from the log's first frame (--cycles-from-first-frame)" in (
        capsys.readouterr().out
    )
    assert not np.array_equal(est0, est2, equal_nan=True)
    m0, m2 = doc0["metrics"], doc2["metrics"]
    assert m2["yaw_max_abs_err_deg"] > 2.0 * m0["yaw_max_abs_err_deg"]
