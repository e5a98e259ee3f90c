"""Property tests: arbitrary frames into a ready ECU never raise and, when not taken,
change no state (SPEC 6: "a frame that fails any check changes nothing and is counted").

Pass criteria (10 000 examples each):
  * ``ObserverEcu.step`` never raises, whatever the frame (any 11/29-bit ID, DLC 0-8 and FD
    lengths up to 64, remote / error / FD / extended flags, any payload);
  * a frame that is not taken (verdict other than OK / OKSOMELOST) leaves the input values,
    the observer state (x, u, y), every estimate sent and the data fields of every receiver
    row exactly as a cycle without that frame; the E2E counter follows it only where the
    E2E design says so (WRONGSEQUENCE and OUT_OF_RANGE with a valid CRC resynchronise);
  * a frame that is taken changes only the values of its own message, and nothing
    non-finite reaches the observer state.
Each example restores the same ready state, runs the cycle with the frame, restores, runs
it without the frame and compares.
"""

from __future__ import annotations

import os
import sys

import can
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vecu.ecu.com import e2e, kernels
from vecu.ecu.runtime import slots as s

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import estimate_slots, ready_ecu, restore, snapshot

ECU, BUS, INPUTS, T0 = ready_ecu()
BASE = snapshot(ECU)
EST = estimate_slots(ECU)
IN_IDS = [int(f) for f in ECU.inputs.frame_id]
OUT_IDS = [int(f) for f in ECU.outputs.frame_id]
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
SETTINGS = settings(
    max_examples=10_000,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
TAKEN = (e2e.OK, e2e.OKSOMELOST)
RESYNC = (e2e.WRONGSEQUENCE, kernels.REJECT_RANGE)
DATA_FIELDS = (e2e.RX_LAST_OK_NS, e2e.RX_N_ACCEPTED, e2e.RX_SM_STATE)


@st.composite
def any_frame(draw) -> can.Message:
    extended = draw(st.booleans())
    if extended:
        fid = draw(st.integers(0, (1 << 29) - 1) | st.sampled_from(IN_IDS + OUT_IDS))
    else:
        fid = draw(st.sampled_from(IN_IDS + OUT_IDS) | st.integers(0, 0x7FF))
    fd = draw(st.booleans())
    n = draw(st.sampled_from(FD_LENGTHS) if fd else st.integers(0, 8))
    remote = draw(st.booleans()) if not fd else False
    error = draw(st.integers(0, 9)) == 0
    data = b"" if remote else draw(st.binary(min_size=n, max_size=n))
    return can.Message(
        arbitration_id=fid,
        is_extended_id=extended,
        is_remote_frame=remote,
        is_error_frame=error,
        is_fd=fd,
        dlc=n,
        data=data,
        check=False,
    )


@st.composite
def protected_frame(draw) -> can.Message:
    """An input frame with a valid E2E header (any counter step) and an arbitrary payload."""
    mi = draw(st.integers(0, len(IN_IDS) - 1))
    length = int(ECU.inputs.layout.msg_i[mi, kernels.M_LENGTH])
    body = bytearray(draw(st.binary(min_size=length, max_size=length)))
    last = int(BASE["rx"][mi, e2e.RX_LAST_COUNTER])
    counter = (last + draw(st.integers(0, 14))) % 15
    data = e2e.protect_bytes(body, int(ECU.inputs.data_id[mi]), counter)
    return can.Message(arbitration_id=IN_IDS[mi], is_extended_id=False, data=data)


def _cycle(frames: list[can.Message]) -> dict:
    restore(ECU, BASE)
    BUS.queue.extend(frames)
    ECU.step(T0)
    n = ECU.stage.n
    return {
        "results": ECU.stage.results[:n].copy(),
        "ids": ECU.stage.ids[:n].copy(),
        **{k: v.copy() for k, v in snapshot(ECU).items()},
    }


WITHOUT = _cycle([])  # the same cycle without the frame (the same for every example)


def _check(msg: can.Message) -> int | None:
    with_frame = _cycle([msg])
    without = WITHOUT
    assert np.isfinite(with_frame["x"]).all()
    assert ECU.c[s.C_CYCLES] == BASE["c"][s.C_CYCLES] + 1
    if with_frame["results"].size == 0:  # error frame: counted, not staged
        assert msg.is_error_frame
        assert with_frame["c"][s.C_ERROR_FRAMES] == BASE["c"][s.C_ERROR_FRAMES] + 1
        verdict = None
    else:
        verdict = int(with_frame["results"][0])
    if verdict in TAKEN:
        mi = ECU.inputs.index_of_id(msg.arbitration_id)
        own = set(ECU.inputs.message_slots(mi))
        others = [k for k in range(ECU.inputs.values.size) if k not in own]
        a, b = with_frame["in_values"][others], without["in_values"][others]
        assert np.array_equal(a, b, equal_nan=True)
        return verdict
    for key in ("in_values", "x", "u", "y"):
        assert np.array_equal(with_frame[key], without[key], equal_nan=True), key
    assert np.array_equal(with_frame["out_values"][EST], without["out_values"][EST], equal_nan=True)
    assert np.array_equal(with_frame["rx"][:, DATA_FIELDS], without["rx"][:, DATA_FIELDS])
    if verdict not in RESYNC:
        lc = e2e.RX_LAST_COUNTER
        assert np.array_equal(with_frame["rx"][:, lc], without["rx"][:, lc])
    assert with_frame["c"][s.C_VALID_MASK] == without["c"][s.C_VALID_MASK]
    assert with_frame["c"][s.C_OUTPUTS_VALID] == without["c"][s.C_OUTPUTS_VALID] == 1
    return verdict


@SETTINGS
@given(any_frame() | protected_frame())
def test_any_frame_never_raises_and_rejected_frames_change_nothing(msg):
    _check(msg)


def teardown_module() -> None:
    BUS.shutdown()
