"""A copy-free one-way bus for lockstep soaks: a sender end and a receiver end.

    tx_end, rx_end = pipe()
    tx_end.send(msg)         # queued by reference for rx_end
    rx_end.recv(0.0)         # -> msg; what rx_end sends is counted and dropped

Unlike ``lockstep.lockstep_pair`` (two-way), the receiver's own frames go nowhere, so a
soak of 1e6 frames never fills a queue that no one drains.
"""

from __future__ import annotations

from collections import deque

import can


class _PipeEnd(can.BusABC):
    """One end of a ``pipe``: the sender end queues, the receiver end reads."""

    def __init__(self, queue: deque, rx: bool) -> None:
        self._q = queue
        self._rx = rx
        self.sent = 0
        self.channel_info = "pipe"
        super().__init__(channel="pipe")
        self._is_shutdown = True  # owns nothing

    def _recv_internal(self, timeout):
        if self._rx and self._q:
            return self._q.popleft(), False
        return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent += 1
        if not self._rx:
            self._q.append(msg)


def pipe() -> tuple[can.BusABC, can.BusABC]:
    """A copy-free one-way bus for lockstep soaks: (sender end, receiver end).

    The sender's frames are queued by reference (python-can's virtual bus deep-copies
    every frame for every receiver, most of a soak's time); the receiver end's own
    sends are counted and discarded. Only for a reader that drains every cycle, before
    the sender reuses its messages (``FaultBus`` copies what it holds longer).
    """
    q: deque = deque()
    return _PipeEnd(q, rx=False), _PipeEnd(q, rx=True)
