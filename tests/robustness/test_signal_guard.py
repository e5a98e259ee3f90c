"""A signal is never lost or mistaken for another error, wherever it lands (tools.cli.shutdown).

In process: ``SignalGuard`` keeps the first signal and raises it; an interrupt that a ctypes
callback dropped is raised again; an error that came out of an interrupt (an extension
module's ImportError) is reported by ``main`` as the interruption (130), not as a traceback;
a signal ignored at start stays ignored. As a subprocess: ``vecu identify`` interrupted while
it imports numba and scipy exits 130 saying "interrupted" and nothing else (it exited -2 in 9
of 30 tries: CPython's ``python -m`` ends by SIGINT after a KeyboardInterrupt has left code run
from a string, even one caught; and it once ran to its end, once printed a traceback).
"""

from __future__ import annotations

import ctypes
import os
import random
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest

from tests.runtime.procgroup import end, sigint_default, start
from vecu.tools.cli import commands, entry
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.shutdown import SignalGuard, Terminated

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _sigint_handled():
    """Ctrl-C as a terminal gives it, even in a test run started with SIGINT ignored."""
    with sigint_default():
        yield


def _wait_for_interrupt(seconds: float) -> None:
    """Python code running for ``seconds`` (where a raised-again interrupt can land)."""
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        time.sleep(0.005)


def test_the_first_signal_is_kept_and_raised():
    with SignalGuard() as guard:
        with pytest.raises(Terminated):
            signal.raise_signal(signal.SIGTERM)
            _wait_for_interrupt(2.0)
        with pytest.raises(KeyboardInterrupt) as caught:
            signal.raise_signal(signal.SIGINT)
            _wait_for_interrupt(2.0)
        assert not isinstance(caught.value, Terminated)
    assert guard.signal_name == "SIGTERM"
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_an_interrupt_dropped_in_a_ctypes_callback_is_raised_again():
    # the handler runs inside the callback; ctypes prints the exception as "ignored" and
    # returns (llvmlite's object-cache notice while numba compiles does this)
    callback = ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signal.SIGINT))
    with SignalGuard() as guard:
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            callback()
            _wait_for_interrupt(5.0)
        assert time.monotonic() - t0 < 4.0
    assert guard.signal_name == "SIGINT"


def test_a_signal_ignored_at_start_stays_ignored():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with SignalGuard() as guard:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            _wait_for_interrupt(0.1)
        assert guard.signal_name is None
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)


@pytest.fixture
def probe(monkeypatch):
    """A subcommand ``probe`` whose work is the function the test gives."""
    work = {}
    mod = types.ModuleType("vecu.tools.cli.commands.probe")
    mod.add_arguments = lambda parser: None
    mod.run = lambda args: work["run"]()
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    monkeypatch.setitem(commands.COMMANDS, "probe", commands.Command("probe", "a test's probe"))
    return work


@pytest.mark.parametrize(
    "error", [ImportError("numba._devicearray failed to import"), UserError("scipy is missing")]
)
def test_an_error_that_came_out_of_an_interrupt_is_reported_as_the_interrupt(probe, capsys, error):
    def work():
        try:
            signal.raise_signal(signal.SIGINT)
            _wait_for_interrupt(2.0)
        except KeyboardInterrupt:
            raise error from None

    probe["run"] = work
    assert entry.main(["probe"]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "vecu probe: interrupted", err


def test_without_a_signal_the_error_is_the_error(probe, capsys):
    def work():
        raise UserError("the tire fit needs scipy")

    probe["run"] = work
    assert entry.main(["probe"]) == 2
    assert "the tire fit needs scipy" in capsys.readouterr().err


def _loading(pid: int, library: str) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux's /proc")
def test_identify_interrupted_while_it_imports_exits_130(tmp_path):
    """Ctrl-C 0.1-0.8 s after numpy's library is mapped (numba, scipy and the DBC codecs still
    to import), ten times: exit 130 and the one line "interrupted" every time."""
    # a log that takes seconds to read (then refused: not our bus), so that the command is
    # still running when the signal comes, whatever the box's speed
    log = tmp_path / "long.log"
    with log.open("w") as f:
        for i in range(300_000):
            f.write(f"({i * 1e-3:.6f}) vcan0 100#0000000000000000\n")
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)}
    rng = random.Random(0)
    seen = []
    for k in range(10):
        out = tmp_path / f"mine{k}.toml"
        p = start([sys.executable, "-m", "vecu.tools.cli", "identify", "--log", str(log),
                   "--base", "cr_vehicle2", "--no-test", "-o", str(out)],
                  cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                  text=True)  # fmt: skip
        try:
            t_end = time.monotonic() + 120
            while not _loading(p.pid, "numpy") and p.poll() is None:
                assert time.monotonic() < t_end, "numpy was not loaded in 120 s"
                time.sleep(0.002)
            time.sleep(rng.uniform(0.1, 0.8))
            p.send_signal(signal.SIGINT)
            _, err = p.communicate(timeout=60)
        finally:
            end(p)
        seen.append((p.returncode, err.strip()))
    bad = [s for s in seen if s != (130, "vecu identify: interrupted")]
    assert not bad, bad
