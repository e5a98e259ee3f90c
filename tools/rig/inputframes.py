"""Plausible, E2E-protected input frames for tests, benchmarks and bench probes.

    frames = InputFrames(ws=60.0)          # constant straight driving
    frames.set(ax=-3.0, swa=0.05)          # change what the next frames carry
    bus_msgs = frames.cycle()              # the 4 input frames of one 10 ms cycle (new objects)
    frames.send(bus)                       # the same, sent from preallocated messages

Each call encodes with the shipped input DBC's codec, so the E2E counters run 0..14
consecutively per message, exactly as the plant's broadcaster sends them.
"""

from __future__ import annotations

import can

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.ecu.runtime.slots import INPUT_MESSAGES

AXLES = (("WHEEL_SPEED_FRONT", ("FL", "FR")), ("WHEEL_SPEED_REAR", ("RL", "RR")))


class InputFrames:
    def __init__(self, ws: float = 60.0, ax: float = 0.0, ay: float = 0.0, yaw: float = 0.0,
                 swa: float = 0.0) -> None:  # fmt: skip
        self.codec = Codec.from_dbc(dbc.path(dbc.INPUTS))
        self.index = [self.codec.message_index(n) for n in INPUT_MESSAGES]
        self._msgs = [can.Message(arbitration_id=int(self.codec.frame_id[mi]), data=bytearray(8),
                                  is_extended_id=False) for mi in self.index]  # fmt: skip
        self.set(ws=ws, ax=ax, ay=ay, yaw=yaw, swa=swa)

    def set(self, ws=None, ax=None, ay=None, yaw=None, swa=None) -> None:
        """Change the physical values of the next frames (None keeps a value)."""
        c = self.codec
        if ws is not None:
            for m, wheels in AXLES:
                vals = {f"WS_{w}": ws for w in wheels} | {f"WS_{w}_QUALITY": 0 for w in wheels}
                c.set_values(c.message_index(m), vals)
        mi = c.message_index("IMU_ACCEL_YAW")
        for k, v in (("AX", ax), ("AY", ay), ("YAW_RATE", yaw)):
            if v is not None:
                c.set_values(mi, {k: v})
        if swa is not None:
            c.set_values(c.message_index("STEERING_ANGLE"), {"SWA": swa})

    def frame_id(self, name: str) -> int:
        return int(self.codec.frame_id[self.codec.message_index(name)])

    def frame(self, name: str) -> can.Message:
        """The next frame of input message ``name`` as a new ``can.Message``."""
        mi = self.codec.message_index(name)
        return can.Message(arbitration_id=int(self.codec.frame_id[mi]),
                           data=bytes(self.codec.encode(mi)), is_extended_id=False)  # fmt: skip

    def cycle(self, skip: tuple[str, ...] = ()) -> list[can.Message]:
        """The input frames of one cycle (all four unless named in ``skip``)."""
        return [self.frame(n) for n in INPUT_MESSAGES if n not in skip]

    def send(self, bus: can.BusABC) -> None:
        """Send one cycle's frames from preallocated messages (no Message per frame)."""
        for mi, msg in zip(self.index, self._msgs, strict=True):
            msg.data[:] = self.codec.encode(mi)
            bus.send(msg)
