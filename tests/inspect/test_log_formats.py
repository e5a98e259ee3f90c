"""Logs written by `vecu dump --log` read back the same frames; readable by other tools."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import can
import pytest

from vecu import dbc
from vecu.tools.cli import main

FIXTURE = Path(__file__).resolve().parents[1] / "data" / "inspect" / "frames.log"
HAS_ASAMMDF = importlib.util.find_spec("asammdf") is not None


def _read(path) -> list[can.Message]:
    with can.LogReader(str(path)) as reader:
        return list(reader)


def _key(m: can.Message):
    return (m.arbitration_id, m.is_extended_id, bytes(m.data), m.dlc)


@pytest.mark.parametrize(
    "suffix",
    [
        ".log",
        ".asc",
        ".blf",
        pytest.param(
            ".mf4",
            marks=pytest.mark.skipif(not HAS_ASAMMDF, reason="asammdf not installed (extra mf4)"),
        ),
    ],
)
def test_round_trip_through_python_can_reader(tmp_path, capsys, suffix):
    out = tmp_path / f"copy{suffix}"
    assert main(["dump", str(FIXTURE), "--log", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    src, back = _read(FIXTURE), _read(out)
    assert [_key(m) for m in back] == [_key(m) for m in src]
    # relative timing survives (ASC stores times relative to its start)
    t_src = [m.timestamp - src[0].timestamp for m in src]
    t_back = [m.timestamp - back[0].timestamp for m in back]
    assert t_back == pytest.approx(t_src, abs=2e-6)


def test_mf4_without_asammdf_is_one_sentence(tmp_path, capsys, monkeypatch):
    from vecu.tools.inspect import logio as logio

    monkeypatch.setattr(logio.importlib.util, "find_spec", lambda name: None)
    assert main(["dump", str(FIXTURE), "--log", str(tmp_path / "x.mf4"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "pip install asammdf" in err and len(err.strip().splitlines()) == 1


def test_cantools_decode_reads_our_log(tmp_path, capsys):
    out = tmp_path / "copy.log"
    assert main(["dump", str(FIXTURE), "--log", str(out), "-q"]) == 0
    r = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", dbc.path(dbc.INPUTS)],
        input=out.read_text(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 9
    assert "WHEEL_SPEED_FRONT(" in lines[0] and "WS_FL: 56.5 rad/s" in lines[0]
    assert "IMU_ACCEL_YAW(" in lines[1] and "AY: 1.25 m/s^2" in lines[1]
    assert "STEERING_ANGLE(" in lines[3] and "SWA: -0.125 rad" in lines[3]


def test_python_can_player_plays_our_log(tmp_path, capsys):
    out = tmp_path / "copy.log"
    assert main(["dump", str(FIXTURE), "--log", str(out), "-q"]) == 0
    r = subprocess.run(
        [sys.executable, "-m", "can.player", "-v", "--ignore-timestamps", "-i", "virtual",
         "-c", "vecu-player-test", str(out)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    shown = [line for line in r.stdout.splitlines() if "ID:" in line]
    assert len(shown) == 9
    assert "0a0" in shown[0].lower()


@pytest.mark.skipif(shutil.which("log2long") is None, reason="can-utils not installed")
def test_can_utils_parse_our_log(tmp_path, capsys):
    """can-utils' log parser (the one canplayer uses) reads every line.

    canplayer itself needs a SocketCAN interface, which this box lacks (no vcan module), so
    log2long (same parser, prints the frames) stands in for it.
    """
    out = tmp_path / "copy.log"
    assert main(["dump", str(FIXTURE), "--log", str(out), "-q"]) == 0
    r = subprocess.run(
        ["log2long"], input=out.read_text(), capture_output=True, text=True, timeout=30
    )
    lines = r.stdout.splitlines()
    assert len(lines) == 9
    assert "0A0   [8]  C7 00 12 16 09 16 00 00" in lines[0]
    assert "123   [2]  01 02" in lines[8]
