"""A throw-away network namespace with multicast on loopback, for cross-process tests.

Loopback only: the namespace has no other interface, so nothing leaves the machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


class NetNs:
    def __init__(self) -> None:
        self.name = f"vecu-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self.ok = False
        self.why = ""

    def __enter__(self) -> NetNs:
        if shutil.which("ip") is None:
            self.why = "the ip command (iproute2) is not installed"
            return self
        r = _ip("netns", "add", self.name)
        if r.returncode != 0:
            self.why = f"ip netns add is not permitted here ({r.stderr.strip()})"
            return self
        for cmd in (
            ["link", "set", "lo", "up"],
            ["link", "set", "lo", "multicast", "on"],
            ["route", "add", "224.0.0.0/4", "dev", "lo"],
        ):
            r = _ip("netns", "exec", self.name, "ip", *cmd)
            if r.returncode != 0:
                self.why = f"cannot set up loopback multicast in the namespace ({r.stderr.strip()})"
                return self
        self.ok = True
        return self

    def prefix(self) -> list[str]:
        return ["ip", "netns", "exec", self.name]

    def __exit__(self, *exc) -> None:
        _ip("netns", "del", self.name)
