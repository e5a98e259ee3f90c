"""Test helpers for the fault tests: a list bus, an input-frame source, ECU snapshots.

Imported by the tests with ``sys.path`` (the tests folders are not packages).
"""

from __future__ import annotations

from collections import deque

import can
import numpy as np

from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.rig.inputframes import InputFrames

PERIOD_NS = 10_000_000
INPUT_NAMES = s.INPUT_MESSAGES
ESTIMATE_MESSAGES = (
    "EST_WHEEL_TORQUE",
    "EST_TIRE_FX",
    "EST_TIRE_FY",
    "EST_TIRE_FZ",
    "EST_VEHICLE_SPEED",
    "EST_VEHICLE_ANGLES",
)


class ListBus(can.BusABC):
    """``recv`` pops queued frames; ``send`` counts (and optionally keeps) what is sent."""

    def __init__(self, keep: bool = False) -> None:
        self.queue: deque = deque()
        self.keep = keep
        self.sent: list[can.Message] = []
        self.n_sent = 0
        self.channel_info = "list"
        super().__init__(channel="list")
        self._is_shutdown = True  # owns nothing: no need to warn when a test forgets it

    def _recv_internal(self, timeout):
        if self.queue:
            return self.queue.popleft(), False
        return None, False

    def send(self, msg, timeout=None):
        self.n_sent += 1
        if self.keep:
            self.sent.append(
                can.Message(
                    arbitration_id=msg.arbitration_id, data=bytes(msg.data), is_extended_id=False
                )
            )


class Inputs(InputFrames):
    """Plausible input frames with consecutive E2E counters (constant straight driving)."""

    def __init__(self, ws: float = 60.0) -> None:
        super().__init__(ws=ws, ax=0.5, ay=0.3, yaw=0.01, swa=0.05)


STATE_ARRAYS = ("x", "u", "y", "c")


def snapshot(ecu: ObserverEcu) -> dict[str, np.ndarray]:
    snap = {k: getattr(ecu, k).copy() for k in STATE_ARRAYS}
    snap["in_values"] = ecu.inputs.values.copy()
    snap["rx"] = ecu.inputs.rx.copy()
    snap["out_values"] = ecu.outputs.values.copy()
    snap["tx_counter"] = ecu.outputs.tx_counter.copy()
    snap["sat"] = ecu.outputs.saturations.copy()
    snap["tx_bytes"] = ecu.tx_bytes.copy()
    return snap


def restore(ecu: ObserverEcu, snap: dict[str, np.ndarray]) -> None:
    for k in STATE_ARRAYS:
        getattr(ecu, k)[:] = snap[k]
    ecu.inputs.values[:] = snap["in_values"]
    ecu.inputs.rx[:] = snap["rx"]
    ecu.outputs.values[:] = snap["out_values"]
    ecu.outputs.tx_counter[:] = snap["tx_counter"]
    ecu.outputs.saturations[:] = snap["sat"]
    ecu.tx_bytes[:] = snap["tx_bytes"]


def estimate_slots(ecu: ObserverEcu) -> np.ndarray:
    """Value slots of every estimate signal (all output messages but the status frame)."""
    o = ecu.outputs
    return np.array(
        [k for name in ESTIMATE_MESSAGES for k in o.message_slots(o.message_index(name))]
    )


def ready_ecu(cycles: int = 40, keep: bool = False, **config):
    """An ECU after ``cycles`` good cycles (inputs valid, estimates valid)."""
    bus = ListBus(keep=keep)
    ecu = ObserverEcu(bus, publish_timing=False, **config)
    ecu.warm_up()
    inputs = Inputs()
    for k in range(cycles):
        bus.queue.extend(inputs.cycle())
        ecu.step(k * PERIOD_NS)
    assert ecu.c[s.C_OUTPUTS_VALID] == 1
    return ecu, bus, inputs, cycles * PERIOD_NS
