"""The fast candump reader (``tools.inspect.candumpread``) reads every line as python-can does."""

from __future__ import annotations

import math
from pathlib import Path

import can
import pytest

from vecu.tools.inspect.candumpread import read_candump

DATA = Path(__file__).resolve().parents[1] / "data"
ATTRS = ("timestamp", "channel", "arbitration_id", "is_extended_id", "is_error_frame",
         "is_remote_frame", "is_fd", "dlc", "is_rx", "bitrate_switch",
         "error_state_indicator")  # fmt: skip
ODD_LINES = [
    "(1.000000) can0 123#0011",
    "(1.1) 0 1A0#",  # a numeric channel, no data
    "(1.2) vcan0 12345678#AABB R",  # extended ID, direction
    "(1.3) can0 123#1122 T",
    "(1.4) can0 123##1AABB",  # CAN FD
    "(1.5) can0 123#R",  # remote
    "(1.6) can0 123#R8",
    "(1.7) can0 20000080#0000000000000000",  # an error frame
    "(1.8) can0 123#ABC",  # odd digits: python-can reads a last nibble as a byte
    "(nan) can0 123#00",
    "(inf) can0 124#00",
    "",
    "   ",
    "(1.9) can0 0x12#00",
    "(2.0)   can1   7FF#FFFFFFFFFFFFFFFF  ",
    "(2.1) can0 123#00\r",
    "(2.2) can0 123456789#00",
    "(2.3) 12 123#00 r",
]
BAD_LINES = ["(1.0) can0 xyz#00", "(1.0) can0", "1.0) can0 123#00 X", "(1.0) can0 123#0G",
             "(abc) can0 123#00"]  # fmt: skip


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b and type(a) is type(b)


def _check(path: Path) -> None:
    with can.LogReader(str(path)) as reader:
        theirs = list(reader)
    ours = list(read_candump(path))
    assert len(ours) == len(theirs)
    for a, b in zip(ours, theirs, strict=True):
        diff = [k for k in ATTRS if not _same(getattr(a, k), getattr(b, k))]
        assert not diff, (b, diff)
        assert bytes(a.data or b"") == bytes(b.data or b"") and type(a.data) is type(b.data)


@pytest.mark.parametrize("name", ["replay/fixcar.log", "inspect/frames.log"])
def test_fixture_logs_read_as_python_can_reads_them(name):
    _check(DATA / name)


def test_odd_lines_read_as_python_can_reads_them(tmp_path):
    p = tmp_path / "odd.log"
    p.write_text("\n".join(ODD_LINES) + "\n(3.0) can0 100#01")  # the last line has no newline
    _check(p)


@pytest.mark.parametrize("bad", BAD_LINES)
def test_a_broken_line_raises_what_python_can_raises(tmp_path, bad):
    p = tmp_path / "bad.log"
    p.write_text(f"(0.5) can0 100#00\n{bad}\n(2.0) can0 100#00\n")
    with can.LogReader(str(p)) as reader, pytest.raises(ValueError) as theirs:
        list(reader)
    ours = read_candump(p)
    assert next(ours).arbitration_id == 0x100  # the frame before it is read
    with pytest.raises(type(theirs.value)) as exc:
        next(ours)
    assert str(exc.value) == str(theirs.value)
