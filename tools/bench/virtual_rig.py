"""The in-process measuring rig: a plant-side bus and an ECU on one python-can virtual bus.

    with virtual_rig("ecu-cycle", publish_timing=False) as rig:
        rig.frames.send(rig.plant)      # one cycle of input frames
        rig.ecu.step(t_ns)
        rig.drain()                     # what the ECU sent, off the clock

The ECU is warmed up (compiled) before it is handed out; both buses are shut down on exit.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import can

from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.rig.inputframes import InputFrames


@dataclass
class VirtualRig:
    plant: can.BusABC
    ecu: ObserverEcu
    frames: InputFrames

    def drain(self, limit: int = 16) -> None:
        """Discard what reached the plant's bus (the ECU's frames)."""
        for _ in range(limit):
            if self.plant.recv(0.0) is None:
                break


@contextmanager
def virtual_rig(tag: str, **ecu_kwargs) -> Iterator[VirtualRig]:
    ch = f"vecu-{tag}-{os.getpid()}-{time.monotonic_ns()}"
    plant = can.Bus(interface="virtual", channel=ch)
    bus = can.Bus(interface="virtual", channel=ch)
    try:
        ecu = ObserverEcu(bus, **ecu_kwargs)
        ecu.warm_up()
        yield VirtualRig(plant, ecu, InputFrames())
    finally:
        plant.shutdown()
        bus.shutdown()
