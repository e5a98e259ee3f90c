"""An in-memory ``can.BusABC``: the FMU's side of the ECU's bus, no sockets, no threads.

    bus = MemoryBus()
    bus.put(msg)            # a frame for the ECU: ``ecu.step`` drains it with ``recv``
    ecu.step(t_ns)          # the ECU's frames are appended to ``bus.sent``
    bus.sent.clear()

The ECU refills its own ``can.Message`` objects in place every cycle, so ``sent`` holds
references that are valid until the next step; the slave reads them right after the step.
"""

from __future__ import annotations

from collections import deque

import can


class MemoryBus(can.BusABC):
    """A queue of frames to receive and a list of the frames sent."""

    def __init__(self, capacity: int = 256) -> None:
        super().__init__(channel="fmu")
        self.channel_info = "in-memory bus of the FMU"
        self._rx: deque[can.Message] = deque(maxlen=capacity)
        self.sent: list[can.Message] = []

    def put(self, msg: can.Message) -> None:
        """Queue a frame for the next ``recv`` (the oldest is dropped past ``capacity``)."""
        self._rx.append(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._rx:
            return self._rx.popleft(), False
        return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)

    def shutdown(self) -> None:
        self._rx.clear()
        self.sent.clear()
        super().shutdown()
