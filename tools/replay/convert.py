"""Another car's frames -> the ECU's input frames (our DBC, fresh E2E counters).

Per cycle, ``ForeignConverter.convert(frames, t)``:
    1. each frame of a message the mapping names is decoded with cantools (the car's DBC;
       slow, fine offline) and every mapped signal converted (``mapping.Source.convert``)
       into the held value of its observer input; references are held the same way;
    2. each of our four input messages one of whose inputs got a new value in this cycle
       is encoded by our ``Codec`` (quantised, E2E header with its own counter) and
       returned as a ``can.Message`` stamped with the cycle's time, qualities 0 (OK).
A message is sent only once every one of its inputs has a value (no made-up zeros at the
start of a log). Frames that cantools cannot decode are counted and skipped. Wheel speeds
are sent as magnitudes: our wheel-speed signals are unsigned, as a passive ABS sensor is.
"""

from __future__ import annotations

import math

import can
import numpy as np

from ecu.com.codec import Codec
from tools.replay.mapping import Mapping

# our input message -> (observer inputs it carries, signal of each), quality signals set to 0
OUR_MESSAGES = {
    "WHEEL_SPEED_FRONT": (("ws_fl", "WS_FL"), ("ws_fr", "WS_FR")),
    "WHEEL_SPEED_REAR": (("ws_rl", "WS_RL"), ("ws_rr", "WS_RR")),
    "IMU_ACCEL_YAW": (("ax", "AX"), ("ay", "AY"), ("yaw_rate", "YAW_RATE")),
    "STEERING_ANGLE": (("swa", "SWA"),),
}
QUALITY = {
    "WHEEL_SPEED_FRONT": ("WS_FL_QUALITY", "WS_FR_QUALITY"),
    "WHEEL_SPEED_REAR": ("WS_RL_QUALITY", "WS_RR_QUALITY"),
    "IMU_ACCEL_YAW": ("IMU_QUALITY",),
    "STEERING_ANGLE": ("SAS_QUALITY",),
}


class ForeignConverter:
    """Converts a foreign car's traffic into our input frames, cycle by cycle."""

    def __init__(self, mapping: Mapping, db, inputs: Codec, channel: str = "vcan0") -> None:
        self.mapping, self.db, self.codec, self.channel = mapping, db, inputs, channel
        self.held = {name: math.nan for name in mapping.inputs}
        self.refs = {name: math.nan for name in mapping.reference}
        # (frame ID, extended) -> [(source, is_reference)]
        self.by_id: dict[tuple[int, bool], list] = {}
        for table, is_ref in ((mapping.inputs, False), (mapping.reference, True)):
            for src in table.values():
                m = db.get_message_by_name(src.message)
                self.by_id.setdefault((m.frame_id, m.is_extended_frame), []).append((src, is_ref))
        self._msgs = []
        for name, fields in OUR_MESSAGES.items():
            mi = inputs.message_index(name)
            slots = [(inp, inputs.signal_slot(name, sig)) for inp, sig in fields]
            q = [inputs.signal_slot(name, sig) for sig in QUALITY[name]]
            self._msgs.append((mi, slots, q, {inp for inp, _ in fields}))
        self.frames_used = 0
        self.frames_undecodable = 0

    def source_ids(self) -> set[tuple[int, bool]]:
        return set(self.by_id)

    def convert(self, frames: list[can.Message], t: float) -> list[can.Message]:
        """Our input frames for one cycle (``t``: timestamp to give them [s])."""
        fresh: set[str] = set()
        for msg in frames:
            entries = self.by_id.get((msg.arbitration_id, msg.is_extended_id))
            if entries is None or msg.is_error_frame or msg.is_remote_frame:
                continue
            try:
                vals = self.db.decode_message(
                    msg.arbitration_id, bytes(msg.data), decode_choices=False
                )
            except Exception:  # cantools: DecodeError, short frames, ...
                self.frames_undecodable += 1
                continue
            self.frames_used += 1
            for src, is_ref in entries:
                v = src.convert(float(vals[src.signal]))
                if is_ref:
                    self.refs[src.name] = v
                else:
                    self.held[src.name] = v
                    fresh.add(src.name)
        out = []
        values = self.codec.values
        for mi, slots, q, names in self._msgs:
            if not (names & fresh) or not all(np.isfinite(self.held[n]) for n in names):
                continue
            for inp, slot in slots:
                v = self.held[inp]
                values[slot] = abs(v) if inp.startswith("ws_") else v
            for slot in q:
                values[slot] = 0.0
            data = bytes(self.codec.encode(mi))
            out.append(
                can.Message(
                    timestamp=t,
                    arbitration_id=int(self.codec.frame_id[mi]),
                    is_extended_id=False,
                    data=data,
                    channel=self.channel,
                )
            )
        return out
