"""Helpers for the runtime tests: test-double buses and input-frame factories."""

from __future__ import annotations

import can
import pytest

from vecu.tools.rig.inputframes import InputFrames


class ScriptedBus(can.BusABC):
    """A bus double: ``recv`` returns queued messages, ``send`` records or raises."""

    def __init__(self, **kwargs) -> None:
        self.queue: list[can.Message] = []
        self.sent: list[can.Message] = []
        self.fail_send = False
        self.fail_recv = False
        self.channel_info = "scripted"
        super().__init__(channel="scripted", **kwargs)

    def _recv_internal(self, timeout):
        if self.fail_recv:
            raise can.CanOperationError("bus off")
        if self.queue:
            return self.queue.pop(0), False
        return None, False

    def send(self, msg, timeout=None):
        if self.fail_send:
            raise can.CanOperationError("Transmit buffer full")
        self.sent.append(
            can.Message(
                arbitration_id=msg.arbitration_id, data=bytes(msg.data), is_extended_id=False
            )
        )

    def shutdown(self):
        super().shutdown()


@pytest.fixture
def scripted_bus():
    bus = ScriptedBus()
    yield bus
    bus.shutdown()


@pytest.fixture
def inputs():
    return InputFrames()
