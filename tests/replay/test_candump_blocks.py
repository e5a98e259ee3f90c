"""The compiled candump reader (``candumpblocks``) against python-can's reader, the oracle:
every frame's values, the unusual lines python-can reads itself, a broken line, and the
memory bound by structure (rows per block, bytes per read)."""

from __future__ import annotations

import gzip
from pathlib import Path

import can
import numpy as np
import pytest

from vecu.tools.cli.errors import UserError
from vecu.tools.replay import candumpblocks
from vecu.tools.replay.candumpblocks import CandumpBlocks
from vecu.tools.replay.frameblock import ERROR, EXTENDED, FD, REMOTE, FrameBlock

DATA = Path(__file__).resolve().parents[1] / "data"
SUBARU = DATA / "subaru-motec" / "can_sample.log.gz"
ODD = [
    "(1700000000.000000) can0 0A0#0102030405060708 R",
    "(1700000000.000100) can0 0A1#01020304 T",
    "(1700000000.000200)\tvcan1\t12345678#DEADBEEF",  # tabs, 29-bit ID, another channel
    "",
    "   ",
    "(1700000000.000300) 0 123#",  # a digit channel (an int), no data
    "(1700000000.000400) can0 123#R",  # remote
    "(1700000000.000500) can0 123##1112233445566778899AABBCCDDEEFF00",  # CAN FD
    "(1700000000.000600) can0 20000080#0000000000000000",  # an error frame
    "(1700000000.0007) can0 7FF#ff00",  # fewer digits, lower-case hex
    "(1.7e9) can0 100#00",  # another notation: python-can's float()
    "(+1700000000.000800) can0 101#00",
    "(-0.000000) can0 102#00",
    "(1700000000.12345678901234567) can0 103#00",  # more digits than an int64 holds
    "(1700000000.000900) can0 104#0011223344556677889900",  # 11 bytes: classic ID, long
    "(1700000000.001000) can0 105#00 R",
    "(1700000000.001100) can0 106#123",  # an odd number of digits
    "(1700000000.001200) can0 0107#00",  # 4 digits: a 29-bit ID (python-can: by the length)
]


def _oracle(path: Path) -> list:
    with can.LogReader(str(path)) as reader:
        return list(reader)


def _blocks(path: Path, rows: int = candumpblocks.BLOCK_ROWS) -> tuple[FrameBlock, list]:
    src = CandumpBlocks(path, rows=rows)
    blocks = list(src)
    assert src.ended and src.count == sum(b.n for b in blocks)
    return FrameBlock.concat(blocks), src.channels.values


def _assert_same(block: FrameBlock, channels: list, msgs: list) -> None:
    assert block.n == len(msgs)
    for i, m in enumerate(msgs):
        data = bytes(m.data)
        assert block.ts[i] == m.timestamp or (np.isnan(block.ts[i]) and np.isnan(m.timestamp))
        assert block.fid[i] == m.arbitration_id, i
        want = (EXTENDED * m.is_extended_id | ERROR * m.is_error_frame
                | REMOTE * m.is_remote_frame | FD * m.is_fd)  # fmt: skip
        assert block.flags[i] == want, i
        assert block.length[i] == len(data), i
        assert bytes(block.data[i, : min(8, len(data))]) == data[:8], i
        assert not block.data[i, len(data) :].any(), i
        assert channels[block.chan[i]] == m.channel and type(channels[block.chan[i]]) is type(
            m.channel
        ), i
    assert block.file_index.tolist() == list(range(block.n))


@pytest.fixture(scope="module")
def subaru_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("subaru") / "can_sample.log"
    with gzip.open(SUBARU, "rb") as f:
        path.write_bytes(f.read())
    return path


def test_the_subaru_log_reads_as_python_can_reads_it(subaru_log):
    block, channels = _blocks(subaru_log, rows=4096)
    _assert_same(block, channels, _oracle(subaru_log))


def test_a_runs_log_reads_as_python_can_reads_it():
    path = DATA / "inspect" / "frames.log"
    _assert_same(*_blocks(path), _oracle(path))


def test_unusual_lines_are_read_by_python_can(tmp_path):
    path = tmp_path / "odd.log"
    path.write_bytes(("\r\n".join(ODD[:8]) + "\r" + "\n".join(ODD[8:]) + "\n").encode())
    block, channels = _blocks(path, rows=3)
    _assert_same(block, channels, _oracle(path))
    assert 0 in channels and "vcan1" in channels  # "0": python-can's int channel


def test_a_broken_line_ends_the_log_after_the_frames_before_it(tmp_path):
    lines = [f"(1700000000.{i:06d}) can0 0A0#00" for i in range(10)]
    lines[7] = "(1700000000.000007) can0 0AZ#00"  # not a hexadecimal ID
    path = tmp_path / "broken.log"
    path.write_text("\n".join(lines) + "\n")
    src = CandumpBlocks(path, rows=4)
    got = []
    with pytest.raises(UserError, match=r"is broken after 7 frames \("):
        for b in src:
            got.append(b.n)
    assert sum(got) == 7  # the frames before the broken line came first


def test_memory_is_a_block_rows_per_block_and_bytes_per_read(subaru_log, monkeypatch):
    lines = len(subaru_log.read_text().splitlines())
    reads = []
    real_open = Path.open

    def spy_open(self, *args, **kwargs):
        fh = real_open(self, *args, **kwargs)
        read = fh.read

        class Spy:
            def __enter__(self):
                return self

            def __exit__(self, *exc):
                fh.close()

            def read(self, n=-1):
                reads.append(n)
                return read(n)

        return Spy()

    monkeypatch.setattr(Path, "open", spy_open)
    monkeypatch.setattr(candumpblocks, "BLOCK_BYTES", 10_000)  # lines cut across reads
    src = CandumpBlocks(subaru_log, rows=1000)
    sizes = [b.n for b in src]
    assert max(sizes) <= 1000 and sum(sizes) == lines
    assert reads and set(reads) == {10_000}  # never the whole file
