"""A bus that accepts every frame and keeps none: a sender's cost without a bus's.

``bench.plant_bench`` times the plant's broadcaster on it.
"""

from __future__ import annotations

import can


class DropBus(can.BusABC):
    """Every frame sent is dropped; ``recv`` has nothing."""

    def __init__(self) -> None:
        self.channel_info = "drop"
        super().__init__(channel="drop")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        pass

    def _recv_internal(self, timeout: float | None):
        return None, False
