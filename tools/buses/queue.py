"""A bus that holds what it is fed for the next drain and drops what is sent.

    bus = QueueBus()
    bus.feed(msg)            # a copy waits for the ECU's recv
    ecu.step(t_ns)           # drains it; the ECU's own frames are dropped

``bench.multimode``'s shadow ECUs: each receives exactly what the main ECU of the run
receives, in the same cycles.
"""

from __future__ import annotations

import collections
import copy

import can


class QueueBus(can.BusABC):
    """Frames fed by the plant side wait here for the ECU's drain; sent frames are dropped."""

    def __init__(self) -> None:
        self.queue: collections.deque[can.Message] = collections.deque()
        self.channel_info = "queue"
        super().__init__(channel="queue")

    def feed(self, msg: can.Message) -> None:
        self.queue.append(copy.copy(msg))

    def recv(self, timeout=None):
        return self.queue.popleft() if self.queue else None

    def _recv_internal(self, timeout):
        return None, False

    def send(self, msg, timeout=None):
        return None
