"""`vecu replay` imports the reader its log's format needs and no other: a candump log is
read by the compiled block reader (python-can's line reader only for unusual lines), any
other format by python-can's reader of it; asammdf (MF4) and pandas are not imported.
Checked on ``sys.modules`` of a fresh process."""

from __future__ import annotations

import gzip
import json
import os
import subprocess
import sys
from pathlib import Path

import can
import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXCAR = ROOT / "tests" / "data" / "replay"
SUBARU = ROOT / "tests" / "data" / "subaru-motec"
WATCHED = ("vecu.tools.replay.candumpblocks", "vecu.tools.replay.candumpparse",
           "vecu.tools.inspect.candumpread", "asammdf", "pandas")  # fmt: skip
PROBE = """
import json, sys
from vecu.tools.cli import main
rc = main(sys.argv[2:])
loaded = {m: sys.modules.get(m) is not None for m in json.loads(sys.argv[1])}
print("LOADED " + json.dumps({"rc": rc, **loaded}))
"""


def _loaded(log: Path, out: Path, dbc: Path, mapping: str) -> dict:
    args = ["replay", str(log), "--dbc", str(dbc), "--mapping", mapping, "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-c", PROBE, json.dumps(WATCHED), *args], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=900)  # fmt: skip
    line = [x for x in run.stdout.splitlines() if x.startswith("LOADED ")]
    assert line, run.stderr
    return json.loads(line[0][len("LOADED ") :])


@pytest.fixture(scope="module")
def asc_log(tmp_path_factory) -> Path:
    """The Subaru log (its mapping reads any channel) as an .asc file."""
    d = tmp_path_factory.mktemp("asc")
    with gzip.open(SUBARU / "can_sample.log.gz", "rb") as f:
        (d / "can_sample.log").write_bytes(f.read())
    path = d / "can_sample.asc"
    with can.LogReader(str(d / "can_sample.log")) as reader, can.ASCWriter(str(path)) as w:
        for msg in reader:
            w.on_message_received(msg)
    return path


def test_a_candump_log_is_read_by_the_block_reader_alone(tmp_path):
    got = _loaded(FIXCAR / "fixcar.log", tmp_path / "out", FIXCAR / "fixcar.dbc",
                  str(FIXCAR / "fixcar.toml"))  # fmt: skip
    assert got["rc"] == 0
    assert got["vecu.tools.replay.candumpblocks"] and got["vecu.tools.replay.candumpparse"]
    assert not got["vecu.tools.inspect.candumpread"]  # no unusual line: python-can's not needed
    assert not got["asammdf"] and not got["pandas"]


def test_another_format_is_read_by_python_can_alone(asc_log, tmp_path):
    got = _loaded(asc_log, tmp_path / "out", SUBARU / "sample_can_spec.dbc", "subaru_motec")
    assert got["rc"] == 0
    assert not got["vecu.tools.replay.candumpblocks"] and not got["vecu.tools.replay.candumpparse"]
    assert not got["vecu.tools.inspect.candumpread"]
    assert not got["asammdf"] and not got["pandas"]
