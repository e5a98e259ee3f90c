"""The replay on blocks (``batch``: numpy per block, the cycles compiled) against the loop
over single frames (``Replayer._run_frames``, what ``--realtime`` and ``--with-inputs``
run), the oracle: the same estimates, qualities, references, counters, streams, IDs seen,
segments and truth score, on another car's logs (two buses, gaps, jumps back, late and
non-finite timestamps) and our own (truth frames, error, remote, FD and 29-bit frames, more
frames in a cycle than the stage holds)."""

from __future__ import annotations

import gzip
from pathlib import Path

import can
import numpy as np
import pytest

from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.mapping.convert import ForeignConverter
from vecu.tools.mapping.setup import load_foreign
from vecu.tools.replay.logsource import LogSource
from vecu.tools.replay.runner import EST_KEYS, Replayer
from vecu.tools.replay.truth import TruthScore

DATA = Path(__file__).resolve().parents[1] / "data"
FIXCAR = DATA / "replay"


def _read(path: Path) -> list:
    with can.LogReader(str(path)) as reader:
        return list(reader)


def _replay(frames, foreign=None, frame_loop: bool = False, params="cr_vehicle2"):
    mapping = foreign.mapping if foreign else None
    ecu = ObserverEcu(None, params=mapping.params_ref if mapping else params,
                      publish_timing=False)  # fmt: skip
    conv = ForeignConverter(mapping, foreign.db, ecu.inputs) if mapping else None
    truth = TruthScore(EST_KEYS) if conv is None else None
    # log_inputs without a writer: the loop frame by frame, nothing else changed
    rep = Replayer(ecu, conv, log_inputs=frame_loop, truth=truth, label="the log")
    res = rep.run(frames)
    return rep, res, truth


def _same(a, b) -> None:
    (rep_a, ra, ta), (rep_b, rb, tb) = a, b
    for k in EST_KEYS:
        np.testing.assert_array_equal(ra.est[k], rb.est[k], err_msg=k)
        np.testing.assert_array_equal(ra.quality[k], rb.quality[k], err_msg=k)
    for k in ra.refs:
        np.testing.assert_array_equal(ra.refs[k], rb.refs[k], err_msg=k)
    for x in ("t", "valid", "segment"):
        np.testing.assert_array_equal(getattr(ra, x), getattr(rb, x), err_msg=x)
    for x in ("cycles", "valid_cycles", "duration_s", "frames_in", "frames_fed", "frames_out",
              "counters", "t0"):  # fmt: skip
        assert getattr(ra, x) == getattr(rb, x), x
    assert list(ra.ids_seen.items()) == list(rb.ids_seen.items())  # counts, first seen first
    assert [vars(s) for s in ra.streams] == [vars(s) for s in rb.streams]
    assert ra.timeline.doc() == rb.timeline.doc()
    assert rep_a.phase == rep_b.phase
    assert rep_a.consistency.result() == rep_b.consistency.result()
    if rep_a.converter is not None:
        ca, cb = rep_a.converter, rep_b.converter
        assert (ca.frames_used, ca.frames_undecodable, ca.other_channel) == (
            cb.frames_used, cb.frames_undecodable, cb.other_channel)  # fmt: skip
    if ta is not None:
        assert ta.frames == tb.frames and ta.metrics() == tb.metrics()


def _shifted(msgs, start: int, dt: float) -> list:
    out = list(msgs[:start])
    for m in msgs[start:]:
        out.append(can.Message(timestamp=m.timestamp + dt, arbitration_id=m.arbitration_id,
                               is_extended_id=m.is_extended_id, data=m.data,
                               channel=m.channel))  # fmt: skip
    return out


def _variants(msgs: list) -> dict[str, list]:
    n = len(msgs)
    late = list(msgs)
    for i in range(0, n - 1, 2):  # neighbours written out of order
        if msgs[i + 1].timestamp - msgs[i].timestamp < 0.003:
            late[i], late[i + 1] = late[i + 1], late[i]
    nan = list(msgs)
    nan[n // 3] = _shifted([msgs[n // 3]], 0, float("nan"))[0]
    t = msgs[n // 2].timestamp  # frames of a mapped ID that are no data to read
    classic = {"arbitration_id": 0x1A0, "is_extended_id": False, "channel": "can0"}
    odd = [can.Message(timestamp=t, is_remote_frame=True, **classic),
           can.Message(timestamp=t, is_error_frame=True, channel="can0"),
           can.Message(timestamp=t, arbitration_id=0x1A0, data=bytes(8), channel="can0"),  # 29 bit
           can.Message(timestamp=t, is_fd=True, data=bytes(12), **classic),
           can.Message(timestamp=t, data=bytes(3), **classic)]  # fmt: skip
    return {
        "as recorded": msgs,
        "odd frames": msgs[: n // 2] + odd + msgs[n // 2 :],
        "a gap": _shifted(msgs, n // 2, 10.0),
        "a jump back": msgs + _shifted(msgs[: n // 4], 0, 0.0),
        "late frames": late,
        "a non-finite stamp": nan,
    }


@pytest.fixture(scope="module")
def fixcar():
    return load_foreign(str(FIXCAR / "fixcar.toml"), FIXCAR / "fixcar.dbc", None)


@pytest.mark.parametrize("variant", ["as recorded", "odd frames", "a gap", "a jump back",
                                     "late frames", "a non-finite stamp"])  # fmt: skip
def test_another_cars_log(fixcar, variant):
    msgs = _variants(_read(FIXCAR / "fixcar.log"))[variant]
    _same(_replay(msgs, fixcar, frame_loop=True), _replay(msgs, fixcar))


def test_wheel_speeds_of_a_negative_sign_are_sent_as_magnitudes(tmp_path):
    text = (FIXCAR / "fixcar.toml").read_text()
    old = 'ws_fl = { message = "WHEEL_SPEEDS", signal = "WHL_FL" }'
    assert old in text
    path = tmp_path / "negative.toml"
    path.write_text(text.replace(old, old[:-2] + ", sign = -1 }"))
    foreign = load_foreign(str(path), FIXCAR / "fixcar.dbc", None)
    msgs = _read(FIXCAR / "fixcar.log")
    _same(_replay(msgs, foreign, frame_loop=True), _replay(msgs, foreign))


def test_the_subaru_log_read_in_blocks(tmp_path):
    log = tmp_path / "can_sample.log"
    with gzip.open(DATA / "subaru-motec" / "can_sample.log.gz", "rb") as f:
        log.write_bytes(f.read())
    foreign = load_foreign("subaru_motec", DATA / "subaru-motec" / "sample_can_spec.dbc", None)
    _same(_replay(_read(log), foreign, frame_loop=True), _replay(LogSource(log), foreign))


@pytest.fixture(scope="module")
def own_log(tmp_path_factory) -> Path:
    from vecu.tools.rig.embedded import EmbeddedRun

    log = tmp_path_factory.mktemp("own") / "traffic.log"
    EmbeddedRun("sine_with_dwell", model="twotrack", seed=1, log_path=log, duration=1.5).run()
    return log


def test_our_own_log_with_its_truth(own_log):
    msgs = _read(own_log)
    _same(_replay(msgs, frame_loop=True), _replay(LogSource(own_log)))
    gap = _shifted(msgs, len(msgs) // 2, 5.0)
    _same(_replay(gap, frame_loop=True), _replay(gap))


def test_our_own_log_with_odd_frames_and_a_crowded_cycle(own_log):
    msgs = _read(own_log)
    t = msgs[400].timestamp
    odd = [
        can.Message(timestamp=t, is_error_frame=True),
        can.Message(timestamp=t, arbitration_id=0x0A0, is_remote_frame=True, is_extended_id=False),
        can.Message(
            timestamp=t, arbitration_id=0x0A0, is_fd=True, data=bytes(12), is_extended_id=False
        ),
        can.Message(timestamp=t, arbitration_id=0x0A0, is_extended_id=True, data=bytes(8)),
        can.Message(timestamp=t, arbitration_id=0x320, is_extended_id=True, data=bytes(8)),
        can.Message(timestamp=t, arbitration_id=0x0B0, is_extended_id=False, data=bytes(3)),
    ]
    t = msgs[800].timestamp  # 300 frames in one cycle (3 stamps: time does not stand still)
    crowd = [can.Message(timestamp=t + 0.001 * (i // 100), arbitration_id=0x0A0 + (i % 2),
                         is_extended_id=False, data=bytes(8)) for i in range(300)]  # fmt: skip
    frames = msgs[:400] + odd + msgs[400:800] + crowd + msgs[800:]
    a, b = _replay(frames, frame_loop=True), _replay(frames)
    _same(a, b)
    assert a[1].counters["stage_overflow"] > 0 and a[1].counters["error_frames"] == 1
    assert a[1].counters["fd_frames"] == 1
