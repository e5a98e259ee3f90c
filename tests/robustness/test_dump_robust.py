"""`vecu dump` on odd logs: broken timestamps, CAN FD frames, two DBCs claiming one ID; its
candump field and channel are exactly what python-can's candump writer writes."""

from __future__ import annotations

import io
import os
import shutil
import sys

import can
import pytest

from vecu import dbc
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.cli.summary import counters_table
from vecu.tools.inspect.decoder import FD_NOTE
from vecu.tools.inspect.lines import candump_field

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import LOG, digest, one_sentence


def _tail(line: str) -> str:
    """A dump line without its timestamp."""
    return line.split(") ", 1)[1]


@pytest.mark.parametrize("suffix", [".log", ".blf", ".asc"])
def test_timestamps_that_are_not_times(vecu, tmp_path, suffix):
    lines = LOG.read_text().splitlines()
    for k, bad in ((1, "nan"), (3, "inf"), (5, "1e300"), (6, "-inf")):
        lines[k] = f"({bad})" + lines[k].split(")", 1)[1]
    log = tmp_path / "odd.log"
    log.write_text("\n".join(lines) + "\n")
    out = tmp_path / f"copy{suffix}"
    rc, text, err = vecu(["dump", str(log), "--log", str(out), "--no-progress"])
    assert rc == 0
    one_sentence(err, "warning: 4 frames have a timestamp that is not a time")
    rc, good, _ = vecu(["dump", str(LOG)])
    # the same verdicts and values as the clean log: time does not enter the E2E check
    assert [_tail(x) for x in text.splitlines()] == [_tail(x) for x in good.splitlines()]
    assert "(0.000000)" in text.splitlines()[1]  # shown with the previous frame's time
    with can.LogReader(str(out)) as reader:
        assert len(list(reader)) == 9


def _fd_copy(line: str, t: str) -> str:
    """The candump line of the same frame sent as CAN FD (flags 0)."""
    head, data = line.split("#", 1)
    return f"({t}) vcan0 {head.split()[-1]}##0{data.split()[0]}"


def test_fd_frames_are_shown_as_fd_and_leave_the_e2e_state_alone(vecu, tmp_path):
    lines = LOG.read_text().splitlines()
    fd = _fd_copy(lines[0], "0.005000")  # a copy of frame 0: REPEATED, were it checked
    log = tmp_path / "fd.log"
    log.write_text("\n".join([lines[0], fd, *lines[1:]]) + "\n")
    rc, text, _ = vecu(["dump", str(log)])
    assert rc == 0
    got = text.splitlines()
    assert got[1].startswith("(0.005000) vcan0 0A0##0C700") and FD_NOTE in got[1]
    assert "e2e=" not in got[1]
    rc, good, _ = vecu(["dump", str(LOG)])
    assert got[:1] + got[2:] == good.splitlines()  # the classic frames judged as without it


def test_the_ecu_counts_fd_frames_and_the_summary_names_them(virtual_channel):
    tx = can.Bus(interface="virtual", channel=virtual_channel)
    rx = can.Bus(interface="virtual", channel=virtual_channel)
    try:
        ecu = ObserverEcu(rx, params="cr_vehicle2")
        for k in range(3):
            tx.send(can.Message(arbitration_id=0x0A0, is_extended_id=False, is_fd=True,
                                data=bytes(8)))  # fmt: skip
            ecu.step(k * 10_000_000)
    finally:
        tx.shutdown()
        rx.shutdown()
    c = ecu.counters()
    assert c["fd_frames"] == 3 and c["frames_taken"] == 0
    assert "(CAN FD 3: the contract is classic CAN)" in counters_table(c)[1]


def test_two_dbcs_with_one_id_are_refused(vecu, tmp_path):
    a = tmp_path / "a.dbc"
    b = tmp_path / "b.dbc"
    shutil.copy(dbc.path(dbc.INPUTS), a)
    text = dbc.path(dbc.INPUTS).read_text().replace("WHEEL_SPEED_FRONT", "OTHER_CAR_FRAME")
    b.write_text(text)
    before = digest(LOG)
    rc, out, err = vecu(["dump", str(LOG), "--dbc", str(a), "--dbc", str(b)])
    assert rc == 2 and out == ""
    one_sentence(err, "0x0A0", "a.dbc (WHEEL_SPEED_FRONT)", "b.dbc (OTHER_CAR_FRAME)")
    assert digest(LOG) == before


@pytest.mark.parametrize(
    "msg",
    [
        can.Message(timestamp=1.5, arbitration_id=0x0A0, is_extended_id=False, data=b"\x01\x02"),
        can.Message(timestamp=2, arbitration_id=0x123, channel=0, is_extended_id=False, data=b""),
        can.Message(timestamp=3, arbitration_id=0x1ABCDEF, channel="7", data=b"\xff"),
        can.Message(
            timestamp=4,
            arbitration_id=0x10,
            channel="vcan1",
            is_remote_frame=True,
            is_extended_id=False,
        ),
        can.Message(
            timestamp=5,
            arbitration_id=0x0A0,
            is_extended_id=False,
            is_fd=True,
            bitrate_switch=True,
            data=bytes(range(12)),
        ),
        can.Message(
            timestamp=6,
            arbitration_id=0x0A0,
            is_extended_id=False,
            is_fd=True,
            error_state_indicator=True,
            bitrate_switch=True,
            data=b"\x00",
        ),
    ],
    ids=["no-channel", "int-channel", "digit-channel", "remote", "fd-brs", "fd-esi-brs"],
)
def test_the_candump_field_is_what_python_can_writes(msg):
    buf = io.StringIO()
    writer = can.CanutilsLogWriter(buf)
    writer.on_message_received(msg)
    written = buf.getvalue().rstrip("\n").removesuffix(" R").removesuffix(" T")
    assert candump_field(msg) == written
