"""Regenerate frames.log (a few of our frames, one corrupted) and expected_dump.txt.

    PYTHONPATH=. python tests/data/inspect/make_fixture.py     (then review the diff)

frames.log: candump -L, channel vcan0, 10 ms apart:
    WHEEL_SPEED_FRONT counters 0, 1, 2; the third with a flipped data bit (CRC ERROR);
    the same frame again (REPEATED); IMU_ACCEL_YAW twice; STEERING_ANGLE; an ECU estimate
    with VX invalid; a frame of an ID no DBC knows (0x123).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import can

from vecu import dbc
from vecu.ecu.com.codec import Codec

HERE = Path(__file__).resolve().parent


def frames() -> list[can.Message]:
    c = Codec.from_dbc(dbc.all_paths(), require_cycle_time=False)
    out = []

    def add(name: str, values: dict, corrupt: bool = False) -> None:
        mi = c.message_index(name)
        c.set_values(mi, values)
        data = bytearray(c.encode(mi))
        if corrupt:
            data[3] ^= 0x04
        out.append(
            can.Message(
                timestamp=0.01 * len(out),
                arbitration_id=int(c.frame_id[mi]),
                is_extended_id=False,
                data=bytes(data),
                channel="vcan0",
            )
        )

    ws = {"WS_FL_QUALITY": 0, "WS_FR_QUALITY": 0}
    add("WHEEL_SPEED_FRONT", {**ws, "WS_FL": 56.5, "WS_FR": 56.41})
    add("IMU_ACCEL_YAW", {"IMU_QUALITY": 0, "AX": -0.5, "AY": 1.25, "YAW_RATE": 0.0312})
    add("WHEEL_SPEED_FRONT", {**ws, "WS_FL": 56.4, "WS_FR": 56.3})
    add("STEERING_ANGLE", {"SAS_QUALITY": 0, "SWA": -0.125})
    add("WHEEL_SPEED_FRONT", {**ws, "WS_FL": 56.3, "WS_FR": 56.2}, corrupt=True)
    out.append(out[-1].__class__(**{**_fields(out[-3]), "timestamp": 0.01 * len(out)}))
    add("IMU_ACCEL_YAW", {"IMU_QUALITY": 1, "AX": -0.52, "AY": 1.3, "YAW_RATE": 0.0318})
    add("EST_VEHICLE_SPEED", {"VX": math.nan, "VY": 0.02, "YAW_RATE": 0.031})
    out.append(
        can.Message(
            timestamp=0.01 * len(out),
            arbitration_id=0x123,
            is_extended_id=False,
            data=b"\x01\x02",
            channel="vcan0",
        )
    )
    return out


def _fields(m: can.Message) -> dict:
    return {
        "arbitration_id": m.arbitration_id,
        "is_extended_id": m.is_extended_id,
        "data": bytes(m.data),
        "channel": m.channel,
    }


def main() -> int:
    writer = can.CanutilsLogWriter(str(HERE / "frames.log"), channel="vcan0")
    for m in frames():
        writer.on_message_received(m)
    writer.stop()
    from vecu.tools.cli import main as vecu

    with (HERE / "expected_dump.txt").open("w") as f:
        old, sys.stdout = sys.stdout, f
        try:
            vecu(["dump", str(HERE / "frames.log")])
        finally:
            sys.stdout = old
    return 0


if __name__ == "__main__":
    sys.exit(main())
