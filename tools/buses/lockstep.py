"""A copy-free in-process bus for lockstep runs: two endpoints that hand frames by reference.

python-can's ``virtual`` bus deep-copies every frame for every receiver and passes it through
a thread-safe ``queue.Queue``: about half the wall time of a lockstep run on the two-track
plant. In lockstep nothing outside the process listens, the one receiver (the ECU) drains
every frame in the same cycle it was sent, and the senders only reuse their ``Message``
objects in a later cycle, so the frame itself can be handed over:

    plant_end, ecu_end = lockstep_pair()
    plant_end.send(msg)          # appended to ecu_end's queue, the same object
    ecu_end.recv(0.0)            # -> msg (never blocks: lockstep has no one to wait for)

What a receiver keeps beyond its cycle it must copy (``tools.faults.FaultBus`` does for the
frames it holds). A sender that holds a frame and sends it later in the cycle (the plant's
senders with a phase, ``plant.broadcast_schedule``) sends a copy of its own (a ring of two
per message in ``plant.broadcaster``): a receiver that drains after the sender's next
encoding (an ECU whose deadline is not after the burst) still reads the bytes that were
sent. Frames are delivered in the order sent; no timestamps are changed (the ECU stamps
with its own receive time); filters are not supported (the ECU has none). ``vecu run``
keeps python-can's ``virtual`` bus by default; ``EmbeddedRun(bus="lockstep")`` (what
``vecu campaign`` uses) takes this one.
"""

from __future__ import annotations

from collections import deque

import can

# [frames] a queue that grows past this was never drained: a programming error, not traffic
MAX_PENDING = 100_000


class LockstepBus(can.BusABC):
    """One endpoint of a pair made by ``lockstep_pair``; ``send`` queues on the peer."""

    def __init__(self, channel: str = "lockstep") -> None:
        self._rx: deque[can.Message] = deque()
        self._peer: LockstepBus | None = None
        self.sent = 0
        self.channel_info = f"lockstep {channel}"
        super().__init__(channel=channel)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """The oldest frame the peer sent, or None at once (``timeout`` is ignored)."""
        rx = self._rx
        return rx.popleft() if rx else None

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        rx = self._rx
        return (rx.popleft() if rx else None), True

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        peer = self._peer
        if peer is None:
            raise can.CanOperationError("lockstep bus endpoint is shut down or unpaired")
        q = peer._rx
        if len(q) >= MAX_PENDING:
            raise can.CanOperationError("lockstep bus: the receiving end is never drained")
        q.append(msg)
        self.sent += 1

    def set_filters(self, filters=None) -> None:
        if filters:
            raise NotImplementedError("the lockstep bus has no receive filters")

    def shutdown(self) -> None:
        if self._peer is not None:
            self._peer._peer = None
            self._peer = None
        self._rx.clear()
        super().shutdown()


def lockstep_pair(channel: str = "lockstep") -> tuple[LockstepBus, LockstepBus]:
    """Two connected endpoints: what one sends, the other receives (by reference)."""
    a, b = LockstepBus(channel), LockstepBus(channel)
    a._peer, b._peer = b, a
    return a, b
