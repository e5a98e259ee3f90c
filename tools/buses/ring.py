"""A bus double for measurements: replays preallocated input cycles, drops what is sent.

It allocates nothing itself (``recv`` returns preallocated messages, ``send`` returns),
so whatever an ECU cycle allocates on it is the ECU's own.
"""

from __future__ import annotations

import can


class RingBus(can.BusABC):
    """Cycle ``k`` of ``frames_by_cycle`` is returned by ``recv`` calls, then one None."""

    def __init__(self, frames_by_cycle: list[list[can.Message]]) -> None:
        self.cycles = frames_by_cycle
        self.k = 0
        self.j = 0
        self.channel_info = "ring"
        super().__init__(channel="ring")

    def recv(self, timeout=None):  # bypasses BusABC.recv: its filtering is not measured here
        frames = self.cycles[self.k]
        if self.j < len(frames):
            msg = frames[self.j]
            self.j += 1
            return msg
        self.j = 0
        self.k = (self.k + 1) % len(self.cycles)
        return None

    def _recv_internal(self, timeout):
        return None, False

    def send(self, msg, timeout=None):
        return None
