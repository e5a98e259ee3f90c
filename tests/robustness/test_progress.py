"""Progress: a tqdm bar on a terminal, plain lines when redirected, nothing when switched
off; a notice when the numba kernels are about to compile (cold cache), none when warm."""

from __future__ import annotations

import io
import os
import sys
from argparse import Namespace

import pytest

from vecu.common.jit import numba_cache_dir
from vecu.tools.cli import progress
from vecu.tools.cli.busopts import describe_bus
from vecu.tools.cli.progress import KERNELS_ECU, Progress, compile_notice, kernels_cold

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import LOG


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_redirected_progress_is_lines_and_ends_once():
    out = io.StringIO()
    with Progress("vecu run", 10.0, "s simulated", stream=out, every_s=0) as bar:
        for k in range(11):
            bar.update_to(float(k))
        bar.update_to(10.0)  # the end reported twice (the runner does): one line
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert lines[0].startswith("vecu run: 10 % (1 of 10 s simulated)")
    assert sum("100 %" in x for x in lines) == 2  # the last update and the closing line
    assert lines[-1].startswith("vecu run: done, 100 % (10 of 10 s simulated) after")


def test_terminal_progress_is_a_tqdm_bar():
    out = Tty()
    with Progress("vecu bench", 4, "sections", stream=out) as bar:
        bar.update_to(2, "latency")
    text = out.getvalue()
    assert "vecu bench:" in text and "%|" in text and "latency" in text


def test_no_progress_prints_nothing():
    for stream in (io.StringIO(), Tty()):
        with Progress("x", 5, stream=stream, enabled=False, every_s=0) as bar:
            bar.update_to(5)
        assert stream.getvalue() == ""


def test_the_compile_notice_follows_the_cache(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    monkeypatch.setenv("VECU_CACHE_DIR", str(tmp_path))
    assert kernels_cold(KERNELS_ECU)
    out = io.StringIO()
    assert compile_notice("vecu ecu", KERNELS_ECU, out)
    progress.last_watch.stop()  # (its watch: tests/cli/test_compile_watch.py)
    assert out.getvalue().count("\n") == 1 and "compiling the numerical kernels" in out.getvalue()
    index = numba_cache_dir() / "ecu" / "runtime" / "cycle.ecu_cycle-230.py311.nbi"
    index.parent.mkdir(parents=True)
    index.write_bytes(b"")
    out = io.StringIO()
    assert not compile_notice("vecu ecu", KERNELS_ECU, out) and out.getvalue() == ""
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    index.unlink()
    assert not kernels_cold(KERNELS_ECU)  # pure Python compiles nothing


def test_dump_of_a_log_into_a_file_reports_progress(vecu, monkeypatch):
    shown = []
    real = Progress.__init__

    def spy(self, label, total, unit="", **kw):
        shown.append((label, total, unit, kw.get("enabled")))
        real(self, label, total, unit, **kw)

    monkeypatch.setattr(Progress, "__init__", spy)
    assert vecu(["dump", str(LOG)])[0] == 0  # stdout captured: not a terminal
    assert shown == [(f"vecu dump {LOG}", 9, "frames", True)]
    shown.clear()
    assert vecu(["dump", str(LOG), "--no-progress"])[0] == 0
    assert shown[0][3] is False


class _Bus:
    channel_info = "unknown"


@pytest.mark.parametrize(
    ("info", "expected"),
    [("unknown", "udp_multicast channel 239.74.163.2"), ("PCAN_USBBUS1 500 kbit", None)],
)
def test_the_ecu_names_the_bus_it_runs_on(info, expected):
    bus = _Bus()
    bus.channel_info = info
    args = Namespace(
        interface="udp_multicast", channel="239.74.163.2", bitrate=None, bus_config=None,
        bus_opt=[], _bus_default=("virtual", "vecu"),
    )  # fmt: skip
    assert describe_bus(bus, args) == (expected or info)
