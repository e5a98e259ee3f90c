"""Throw-away network namespaces for cross-process runs on one host, and real-time prefixes.

``NetNs`` creates a namespace with only a loopback interface, multicast on and a route
for 224.0.0.0/4 via lo, so python-can's ``udp_multicast`` bus works between processes
started with ``NetNs.prefix()`` and nothing leaves the machine. Where ``ip netns`` is
not permitted, ``ok`` is False and ``why`` says why (callers skip with that reason).

``rt_prefix(priority)`` is ``["chrt", "-f", priority]`` where SCHED_FIFO is permitted, else
``[]``: a process started with it keeps its period on a loaded machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


class NetNs:
    def __init__(self, tag: str = "vecu") -> None:
        self.name = f"{tag}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self.ok = False
        self.why = ""
        self._created = False

    def __enter__(self) -> NetNs:
        if shutil.which("ip") is None:
            self.why = "the ip command (iproute2) is not installed"
            return self
        r = _ip("netns", "add", self.name)
        if r.returncode != 0:
            self.why = f"ip netns add is not permitted here ({r.stderr.strip()})"
            return self
        self._created = True
        for cmd in (["link", "set", "lo", "up"], ["link", "set", "lo", "multicast", "on"],
                    ["route", "add", "224.0.0.0/4", "dev", "lo"]):  # fmt: skip
            r = _ip("netns", "exec", self.name, "ip", *cmd)
            if r.returncode != 0:
                self.why = f"cannot set up loopback multicast in the namespace ({r.stderr.strip()})"
                return self
        self.ok = True
        return self

    def prefix(self) -> list[str]:
        """Command prefix that runs a program inside the namespace."""
        return ["ip", "netns", "exec", self.name]

    def __exit__(self, *exc) -> None:
        if self._created:
            _ip("netns", "del", self.name)


def rt_prefix(priority: int = 50) -> list[str]:
    """``chrt -f priority`` where SCHED_FIFO is permitted, else nothing."""
    if shutil.which("chrt") is None:
        return []
    r = subprocess.run(["chrt", "-f", str(priority), "true"], capture_output=True, timeout=30)
    return ["chrt", "-f", str(priority)] if r.returncode == 0 else []
