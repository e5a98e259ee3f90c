"""Subprocesses a test starts: each in a process group of its own, ended whatever happens.

    with Child([...]) as ecu:          # start_new_session: the child leads its own group
        ecu.wait_for("running on")     # a line on its stderr (stdout: ``stream="out"``)
        ...
    # leaving the block: SIGTERM to the whole group, SIGKILL after GRACE_S, pipes closed

``start(cmd, **popen)`` and ``end(proc)`` do the same for a bare ``subprocess.Popen``. The
group, not the child alone, is signalled: a command that forks (``ip netns exec``, a shell,
a worker pool) leaves nothing behind. SIGTERM first, so a command that cleans up on it
(vecu: temporary files, locks, the bus) gets the chance; SIGKILL after the grace period, so
a child that ignores signals (a test run started with ``trap '' INT`` passes SIG_IGN on to
every child) never keeps a test waiting or outlives it.

``sigint_default()``: SIGINT handled in this process while the block runs, so that the
children it starts get SIGINT's default (a terminal's Ctrl-C) even when the test run itself
was started with SIGINT ignored (SIG_IGN is inherited through exec, a handler is not): the
tests that interrupt a command with SIGINT mean a user's Ctrl-C. ``start`` uses it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable

GRACE_S = 10.0  # [s] from SIGTERM to SIGKILL of the group


@contextlib.contextmanager
def sigint_default():
    """Python's SIGINT handler in place of an inherited SIG_IGN while the block runs (main
    thread; module docstring); elsewhere nothing changes."""
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if not ignored or threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def start(cmd: list[str], **popen) -> subprocess.Popen:
    """``subprocess.Popen(cmd, **popen)`` in a new session (its own process group), with
    SIGINT's default disposition (``sigint_default``)."""
    with sigint_default():
        return subprocess.Popen(cmd, start_new_session=True, **popen)


def _signal_group(pgid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, sig)


def _exited(pid: int, timeout: float) -> bool:
    """Whether ``pid`` exited within ``timeout`` seconds; it is NOT reaped (``WNOWAIT``), so
    its pid, the group's id, cannot be given to another process meanwhile."""
    t_end = time.monotonic() + timeout
    while True:
        try:
            info = os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:  # reaped elsewhere already
            return True
        if info is not None:
            return True
        if time.monotonic() >= t_end:
            return False
        time.sleep(0.02)


def end(proc: subprocess.Popen, sig: int = signal.SIGTERM, grace: float = GRACE_S) -> None:
    """End ``proc``'s whole process group (started by ``start``): ``sig``, then SIGKILL after
    ``grace`` seconds; ``proc`` is reaped. Safe to call twice and on an ended process."""
    pgid = proc.pid
    if proc.returncode is None:
        if not _exited(proc.pid, 0.0):
            _signal_group(pgid, sig)
            _exited(proc.pid, grace)
        # the leader is a zombie or still running, its id still names the group: whatever
        # it left behind (children of a fork, a worker) goes with it
        _signal_group(pgid, signal.SIGKILL)
        proc.wait()
    else:  # reaped by the test: members of the group, if any, still hold its id
        _signal_group(pgid, signal.SIGKILL)


class Child:
    """``cmd`` in a session of its own; its stdout and stderr lines collected by threads
    (``stdout=False``: not captured); ``stdin=True``: a pipe for ``send``."""

    def __init__(
        self, cmd: list[str], *, stdin: bool = False, stdout: bool = True, **popen
    ) -> None:
        self.p = start(
            cmd,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE if stdout else subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            **popen,
        )
        self.out: list[str] = []
        self.err: list[str] = []
        streams = [(self.p.stderr, self.err)] + ([(self.p.stdout, self.out)] if stdout else [])
        self._pumps = [
            threading.Thread(target=self._pump, args=pair, daemon=True) for pair in streams
        ]
        for t in self._pumps:
            t.start()

    @staticmethod
    def _pump(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line)

    def __enter__(self) -> Child:
        return self

    def __exit__(self, *_exc) -> None:
        self.end()

    @property
    def pid(self) -> int:
        return self.p.pid

    def text(self) -> str:
        """Everything it printed so far (stdout, then stderr)."""
        return "".join(self.out) + "".join(self.err)

    def wait_for(self, text: str | Callable[[], bool], timeout: float, stream: str = "err"):
        """Until ``text`` is in a line of ``stream`` (or the callable is true); an
        AssertionError when the child ends first or after ``timeout`` seconds."""
        lines = self.err if stream == "err" else self.out

        def seen() -> bool:
            return text() if callable(text) else any(text in line for line in list(lines))

        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if seen():
                return
            if self.p.poll() is not None:
                time.sleep(0.1)  # its last lines
                if seen():
                    return
                raise AssertionError(
                    f"{text!r} not seen: it ended with {self.p.returncode}: {self.text()[-3000:]}"
                )
            time.sleep(0.02)
        raise AssertionError(f"{text!r} not seen in {timeout} s: {self.text()[-3000:]}")

    def send(self, line: str) -> None:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()

    def stop(self, sig: int, timeout: float) -> int:
        """Send ``sig`` to the child; its exit status once it ended (AssertionError after
        ``timeout`` seconds: ``end``, from the ``with`` block, then kills its group)."""
        self.p.send_signal(sig)
        return self.wait(timeout)

    def wait(self, timeout: float) -> int:
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"still running after {timeout} s: {self.text()[-3000:]}"
            ) from None

    def end(self) -> None:
        """End its process group (``end``), then collect the last lines and close the pipes."""
        end(self.p)
        for t in self._pumps:
            t.join(timeout=10)
        for s in (self.p.stdin, self.p.stdout, self.p.stderr):
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()
