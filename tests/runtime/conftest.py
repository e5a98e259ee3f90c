"""Helpers for the runtime tests: test-double buses and input-frame factories."""

from __future__ import annotations

import can
import pytest

import dbc
from ecu.com.codec import Codec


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


class InputFrames:
    """Encodes plausible input frames with consecutive E2E counters."""

    def __init__(self) -> None:
        self.codec = Codec.from_dbc(dbc.path(dbc.INPUTS))
        self.set(ws=60.0, ax=0.0, ay=0.0, yaw=0.0, swa=0.0)

    def set(self, ws=None, ax=None, ay=None, yaw=None, swa=None) -> None:
        c = self.codec
        if ws is not None:
            for m, wheels in (
                ("WHEEL_SPEED_FRONT", ("FL", "FR")),
                ("WHEEL_SPEED_REAR", ("RL", "RR")),
            ):
                c.set_values(
                    c.message_index(m),
                    {f"WS_{w}": ws for w in wheels} | {f"WS_{w}_QUALITY": 0 for w in wheels},
                )
        mi = c.message_index("IMU_ACCEL_YAW")
        for k, v in (("AX", ax), ("AY", ay), ("YAW_RATE", yaw)):
            if v is not None:
                c.set_values(mi, {k: v})
        if swa is not None:
            c.set_values(c.message_index("STEERING_ANGLE"), {"SWA": swa})

    def frame(self, name: str) -> can.Message:
        mi = self.codec.message_index(name)
        return can.Message(
            arbitration_id=int(self.codec.frame_id[mi]),
            data=bytes(self.codec.encode(mi)),
            is_extended_id=False,
        )

    def cycle(self, skip: tuple[str, ...] = ()) -> list[can.Message]:
        return [
            self.frame(n)
            for n in ("WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR", "IMU_ACCEL_YAW", "STEERING_ANGLE")
            if n not in skip
        ]


@pytest.fixture
def scripted_bus():
    bus = ScriptedBus()
    yield bus
    bus.shutdown()


@pytest.fixture
def inputs():
    return InputFrames()
