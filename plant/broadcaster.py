"""The plant's CAN broadcaster: sensor frames (vecu_inputs.dbc) and truth frames
(vecu_truth.dbc) on an injected python-can bus, at the DBC cycle times.

Schedule (absolute, no drift): the k-th frame of message m is due at
``k * cycle_m + phase_m`` [ns of simulated time], k = 0, 1, ...; ``cycle_m`` is the DBC
cycle-time attribute (``Encoder.cycle_ns``). The default phase is 0 for every message: the
sensors are sampled together at the frame instant and the truth frames carry the truth of
that same instant, so a log scores estimates without any time alignment. (At 500 kbit/s the
13 frames of one instant take about 3.3 ms on the wire; pass ``phase_ns`` to spread them.)
``send_due(t_ns, truth)`` sends every message due at or before t_ns once; if the caller
was late by more than a cycle the missed slots are skipped (counted in ``skipped``), never
sent in a burst, and the schedule stays on its grid. The schedule is integer arithmetic in one
compiled call per instant (``due_entries``), and an instant before the next due time
(``next_due_ns``, kept) returns at once.

Senders' phases (the sensor file's ``[schedule.*]``, ``plant.broadcast_schedule``): a message
with a send phase is sampled and encoded at its slot as every other one, and its frame is held
(its preallocated ``can.Message``) until ``slot + phase + jitter_k`` [ns], integer draws seeded
from the suite's seed; ``next_due_ns`` includes the held frames, so a caller that calls
``send_due`` at every ``next_due_ns()`` puts each frame on the bus at its own instant (the
frame's ``timestamp``). A held frame due at or before ``t_ns`` leaves before the slots of
``t_ns`` are encoded (``send_held``). Without a schedule no frame is held: the same frames,
bytes and order as before.

Data path per instant: ``suite.sample(t_ns)`` -> measurement vector -> ``inputs.values``
(through an index table built once) -> ``inputs.encode_many`` of the due input messages, one
compiled call (``plant.contract.encoder``: DBC rounding and saturation, the bit placement
cantools reads from the DBC, E2E header); the truth likewise (``truth_values``, then
``truth.encode_many``) -> each due message's preallocated ``can.Message`` (its ``data`` *is*
the encoder's bytearray) -> ``bus.send``, in the order of the messages (inputs first).
``Message.timestamp`` is set to the simulated time [s]; buses that keep it (virtual with
``preserve_timestamps=True``) deliver it. A ``can.CanOperationError`` on send is counted in
``send_errors`` and the frame is lost (its E2E counter has advanced, so a receiver sees the
loss), never raised. Any other exception from the bus or a listener propagates; the frames of
that instant not sent by then are lost the same way (not counted in ``sent``).

The plant is a supplier of its own on the bus: it reads the contract (the DBC) with cantools
and writes the E2E header from the SPEC's definition (``plant.contract``); it shares no code
with the ECU's codec, so a misreading of the contract on either side shows in every test
that has the ECU decode the plant's frames.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping

import can
import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.broadcast_schedule import NO_DUE, HeldFrames, Schedule
from vecu.plant.contract.encoder import Encoder, as_encoder
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.suite import SensorSuite

log = logging.getLogger(__name__)

_W = ("FL", "FR", "RL", "RR")
_FRONT, _REAR = "WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR"

# (message, signal, measurement slot): every data signal of vecu_inputs.dbc
INPUT_SIGNALS: tuple[tuple[str, str, int], ...] = (
    *((_FRONT if w < 2 else _REAR, f"WS_{_W[w]}", S.WS + w) for w in range(4)),
    *((_FRONT if w < 2 else _REAR, f"WS_{_W[w]}_QUALITY", S.WS_QUALITY + w) for w in range(4)),
    ("IMU_ACCEL_YAW", "AX", S.AX),
    ("IMU_ACCEL_YAW", "AY", S.AY),
    ("IMU_ACCEL_YAW", "YAW_RATE", S.YAW_RATE),
    ("IMU_ACCEL_YAW", "IMU_QUALITY", S.IMU_QUALITY),
    ("STEERING_ANGLE", "SWA", S.SWA),
    ("STEERING_ANGLE", "SAS_QUALITY", S.SAS_QUALITY),
)

# (message, signal, truth slot): direct copies from plant.truth
TRUTH_SIGNALS: tuple[tuple[str, str, int], ...] = (
    ("TRUTH_VEHICLE_SPEED", "VX", T.VX),
    ("TRUTH_VEHICLE_SPEED", "VY", T.VY),
    ("TRUTH_VEHICLE_SPEED", "YAW_RATE", T.YAW_RATE),
    ("TRUTH_VEHICLE_ANGLES", "SIDESLIP", T.SIDESLIP),
    *(("TRUTH_WHEEL_TORQUE", f"T_{_W[w]}", T.TORQUE + w) for w in range(4)),
    *(("TRUTH_TIRE_FX", f"FX_{_W[w]}", T.FX + w) for w in range(4)),
    *(("TRUTH_TIRE_FY", f"FY_{_W[w]}", T.FY + w) for w in range(4)),
    *(("TRUTH_TIRE_FZ", f"FZ_{_W[w]}", T.FZ + w) for w in range(4)),
    # what identification needs beyond the estimates' truth (``vecu identify``)
    *(("TRUTH_WHEEL_SPEED", f"OMEGA_{_W[w]}", T.OMEGA + w) for w in range(4)),
    ("TRUTH_BODY", "ROLL", T.ROLL),
    ("TRUTH_BODY", "PITCH", T.PITCH),
    ("TRUTH_BODY", "AX", T.AX),
    ("TRUTH_BODY", "AY", T.AY),
    *(("TRUTH_ROAD_WHEEL_ANGLE", f"DELTA_{_W[w]}", T.DELTA + w) for w in range(4)),
)
# derived: YAW_ANGLE = yaw wrapped to [-pi, pi), YAW_TURNS = whole turns (T.YAW unwrapped)
TRUTH_YAW = ("TRUTH_VEHICLE_ANGLES", "YAW_ANGLE", "YAW_TURNS")


# slots of the schedule's state ``state``
ST_N_IN, ST_N_TRUTH, ST_SKIPPED, ST_NEXT = range(4)


@kernel
def copy_slots(dst, dst_idx, src, src_idx):
    """dst[dst_idx[k]] = src[src_idx[k]] for every k (no temporaries)."""
    for k in range(dst_idx.shape[0]):
        dst[dst_idx[k]] = src[src_idx[k]]


@kernel
def truth_values(values, dst, truth, src, yaw_slot, turns_slot) -> None:
    """The truth encoder's ``values`` from ``truth``: the direct copies, then the yaw as
    ``wrap_yaw`` splits it."""
    copy_slots(values, dst, truth, src)
    yaw = truth[T.YAW]
    if not math.isfinite(yaw):
        values[yaw_slot] = math.nan
        values[turns_slot] = math.nan
        return
    turns = np.floor((yaw + math.pi) / (2.0 * math.pi))
    values[yaw_slot] = yaw - 2.0 * math.pi * turns
    values[turns_slot] = turns


@kernel
def due_entries(t_ns, next_k, cycle, phase, is_input, mi, due, in_mis, tr_mis, sent,
                state) -> int:  # fmt: skip
    """The entries due at ``t_ns`` into ``due`` (their messages into ``in_mis`` / ``tr_mis``,
    counts in ``state``), each moved to its next slot after ``t_ns`` (the slots passed over
    added to ``state[ST_SKIPPED]``) and counted in ``sent``; ``state[ST_NEXT]``: the next due
    time. Returns the number of entries due."""
    nd = 0
    n_in = 0
    n_tr = 0
    nxt = NO_DUE
    for e in range(next_k.shape[0]):
        k = next_k[e]
        if k * cycle[e] + phase[e] <= t_ns:
            due[nd] = e
            nd += 1
            if is_input[e]:
                in_mis[n_in] = mi[e]
                n_in += 1
            else:
                tr_mis[n_tr] = mi[e]
                n_tr += 1
            k_new = (t_ns - phase[e]) // cycle[e] + 1
            state[ST_SKIPPED] += k_new - k - 1
            next_k[e] = k_new
            sent[e] += 1
        t_next = next_k[e] * cycle[e] + phase[e]
        if t_next < nxt:
            nxt = t_next
    state[ST_N_IN] = n_in
    state[ST_N_TRUTH] = n_tr
    state[ST_NEXT] = nxt
    return nd


def wrap_yaw(yaw: float) -> tuple[float, float]:
    """(angle in [-pi, pi), whole turns) with yaw = angle + 2 pi turns; NaN stays NaN."""
    if not math.isfinite(yaw):
        return math.nan, math.nan
    turns = math.floor((yaw + math.pi) / (2.0 * math.pi))
    return yaw - 2.0 * math.pi * turns, float(turns)


def _table(enc: Encoder, rows) -> tuple[np.ndarray, np.ndarray, list[int]]:
    dst = np.array([enc.signal_slot(m, s) for m, s, _ in rows], dtype=np.int64)
    src = np.array([slot for _, _, slot in rows], dtype=np.int64)
    msgs = list(dict.fromkeys(enc.message_index(m) for m, _, _ in rows))
    return dst, src, msgs


def _check_covered(enc: Encoder, msgs: list[int], covered: set[int]) -> None:
    """Every data signal of a scheduled message must have a source (else it would send 0)."""
    for mi in msgs:
        for k in enc.message_slots(mi):
            if k not in covered:
                m, s = enc.signal_names[k]
                raise ConfigError(
                    f"signal {s} of message {m} has no source in the plant; "
                    "use the shipped DBC or map the signal in plant/broadcaster.py"
                )


class Broadcaster:
    """Sends the sensor frames and (optionally) the truth frames when they are due.

    ``inputs`` and ``truth`` are the contracts to send (``Encoder``, a cantools database or
    DBC path(s)); ``truth=None`` sends no truth frames. The broadcaster owns the encoders'
    ``values`` and counters.
    """

    def __init__(
        self,
        bus: can.BusABC,
        suite: SensorSuite,
        inputs,
        truth=None,
        phase_ns: Mapping[str, int] | None = None,
        schedule: Schedule | None = None,
    ) -> None:
        self.bus = bus
        self.suite = suite
        self.inputs = inputs = as_encoder(inputs)
        self.truth = truth = None if truth is None else as_encoder(truth)
        self._in_dst, self._in_src, in_msgs = _table(inputs, INPUT_SIGNALS)
        _check_covered(inputs, in_msgs, set(self._in_dst.tolist()))
        entries = [(inputs, mi, True) for mi in in_msgs]
        if truth is not None:
            self._tr_dst, self._tr_src, tr_msgs = _table(truth, TRUTH_SIGNALS)
            self._yaw_slot = truth.signal_slot(TRUTH_YAW[0], TRUTH_YAW[1])
            self._turns_slot = truth.signal_slot(TRUTH_YAW[0], TRUTH_YAW[2])
            covered = set(self._tr_dst.tolist()) | {self._yaw_slot, self._turns_slot}
            _check_covered(truth, tr_msgs, covered)
            entries += [(truth, mi, False) for mi in tr_msgs]
        phase_ns = dict(phase_ns or {})
        self.names: list[str] = []
        self._enc: list[Encoder] = []
        self._mi: list[int] = []
        self._is_input: list[bool] = []
        self._msg: list[can.Message] = []
        self.cycle_ns: list[int] = []
        self.phase_ns: list[int] = []
        for enc, mi, is_input in entries:
            name = enc.message_names[mi]
            cycle = int(enc.cycle_ns[mi])
            phase = int(phase_ns.pop(name, 0))
            if cycle <= 0:
                raise ConfigError(f"message {name} has no positive cycle time in the DBC")
            if not 0 <= phase < cycle:
                raise ConfigError(f"phase of {name} must be in [0, {cycle}) ns, got {phase}")
            self.names.append(name)
            self._enc.append(enc)
            self._mi.append(mi)
            self._is_input.append(is_input)
            self.cycle_ns.append(cycle)
            self.phase_ns.append(phase)
            # data is the encoder's own bytearray: encode() fills the frame in place
            self._msg.append(
                can.Message(
                    arbitration_id=int(enc.frame_id[mi]),
                    is_extended_id=enc.is_extended[mi],
                    dlc=int(enc.length[mi]),
                    data=enc.frames[mi],
                )
            )
        if phase_ns:
            raise ConfigError(f"phase given for unknown message(s): {', '.join(phase_ns)}")
        if schedule is None:  # the sensor file's, else every frame at its slot
            schedule = getattr(getattr(suite, "cfg", None), "schedule", None) or Schedule()
        seed = int(getattr(suite, "seed", 0))
        self.hold = HeldFrames(schedule, seed, self.names, self._is_input, self.cycle_ns)
        self.holds = self.hold.active  # False: no frame is ever held (the old path)
        # a held frame leaves as a copy, from a ring of two messages of its own: its slot's
        # next encoding refills the encoder's bytes (the message sent at once) while a
        # receiver that drains once per cycle, possibly after that (``tools.buses.lockstep``
        # hands frames by reference), may still hold the held one
        self._ring = [[self._copy_of(e) for _ in range(2)] if d else [] for e, d in
                      enumerate(self.hold.delay_ns)]  # fmt: skip
        self._ring_k = [0] * len(self.names)
        self._out = list(self._msg)  # what ``send_held`` sends per entry
        n = len(self.names)
        self._n = n
        self._next_k = np.zeros(n, dtype=np.int64)  # index of the next frame of each message
        self._cycle = np.array(self.cycle_ns, dtype=np.int64)
        self._phase = np.array(self.phase_ns, dtype=np.int64)
        self._is_input_a = np.array(self._is_input, dtype=np.bool_)
        self._mi_a = np.array(self._mi, dtype=np.int64)
        self._due = np.zeros(n, dtype=np.int64)  # entries due at this instant
        self._in_mis = np.zeros(n, dtype=np.int64)  # their input messages
        self._tr_mis = np.zeros(n, dtype=np.int64)  # their truth messages
        self._state = np.zeros(4, dtype=np.int64)  # slots ST_*
        self._all = list(range(n))
        self._next_due = min(self.phase_ns)  # [ns] (every message's first slot k = 0)
        self.sent = np.zeros(n, dtype=np.int64)  # frames sent per message
        self.send_errors = 0  # can.CanOperationError on send
        self.listeners: list = []  # callables(msg) called with each frame sent (logging)
        # [ns] finest grid of the send instants; with a jitter (``jittered``) frames leave off
        # any grid: a real-time sender waits for each ``next_due_ns()`` instead
        self.tick_ns = math.gcd(*self.cycle_ns, *self.phase_ns, *self.hold.delay_ns)
        self.jittered = any(self.hold.jitter_ns)

    @property
    def skipped(self) -> int:
        """Schedule slots missed because send_due was called late."""
        return int(self._state[ST_SKIPPED])

    def next_due_ns(self) -> int:
        """The earliest simulated time [ns] at which a frame is due."""
        return self._next_due

    def send_due(self, t_ns: int, truth_vec: np.ndarray | None) -> int:
        """Send every message due at or before ``t_ns``; returns the frames sent."""
        if t_ns < self._next_due:
            return 0
        if truth_vec is None and self.truth is not None and self._truth_due(t_ns):
            raise ValueError("send_due needs the truth vector when truth frames are on")
        st = self._state
        sent = self.send_held(t_ns) if self.holds else 0
        nd = due_entries(t_ns, self._next_k, self._cycle, self._phase, self._is_input_a,
                         self._mi_a, self._due, self._in_mis, self._tr_mis, self.sent,
                         st)  # fmt: skip
        self._next_due = int(st[ST_NEXT])
        n_in, n_tr = int(st[ST_N_IN]), int(st[ST_N_TRUTH])
        if n_in:
            meas = self.suite.sample(t_ns)
            copy_slots(self.inputs.values, self._in_dst, meas, self._in_src)
            self.inputs.encode_many(self._in_mis, n_in)
        if n_tr:
            enc = self.truth
            truth_values(enc.values, self._tr_dst, truth_vec, self._tr_src, self._yaw_slot,
                         self._turns_slot)  # fmt: skip
            enc.encode_many(self._tr_mis, n_tr)
        if not self.holds:
            return self._send(self._all if nd == self._n else self._due[:nd].tolist(), t_ns)
        nn = self.hold.hold(t_ns, self._due, nd, self._cycle, self._phase, self.sent)
        self._next_due = min(self._next_due, self.hold.next_ns)
        return sent + self._send(self.hold.now[:nn].tolist(), t_ns)

    def send_held(self, t_ns: int) -> int:
        """Send the held frames due at or before ``t_ns`` (their bytes as encoded at their
        slot); returns the frames sent."""
        n = self.hold.release(t_ns, self.sent)
        if n == 0:
            return 0
        self._next_due = min(self.hold.next_ns, self._next_slot())
        entries = self.hold.now[:n].tolist()
        for e in entries:
            k = self._ring_k[e] = 1 - self._ring_k[e]
            msg = self._out[e] = self._ring[e][k]
            msg.data[:] = self._msg[e].data
        return self._send(entries, t_ns, self._out)

    def _copy_of(self, e: int) -> can.Message:
        m = self._msg[e]
        return can.Message(arbitration_id=m.arbitration_id, is_extended_id=m.is_extended_id,
                           dlc=m.dlc, data=bytearray(m.data))  # fmt: skip

    def _next_slot(self) -> int:
        return int((self._next_k * self._cycle + self._phase).min())

    def _truth_due(self, t_ns: int) -> bool:
        due = zip(self._next_k.tolist(), self.cycle_ns, self.phase_ns, self._is_input, strict=True)
        return any(k * c + p <= t_ns and not inp for k, c, p, inp in due)

    def _send(self, entries: list[int], t_ns: int, msgs: list | None = None) -> int:
        """Put the encoded frames of ``entries`` on the bus (``due_entries`` counted them in
        ``sent``: a frame not sent is taken off again); ``msgs``: per entry (the encoders'
        own by default)."""
        ts = t_ns * 1e-9
        send, listeners = self.bus.send, self.listeners
        msgs = self._msg if msgs is None else msgs
        sent = 0
        handed = 0  # entries whose frame the bus took or refused
        try:
            for e in entries:
                msg = msgs[e]
                msg.timestamp = ts
                try:
                    send(msg)
                except can.CanOperationError as exc:
                    handed += 1
                    self._refused(e, exc)
                    continue
                handed += 1
                sent += 1
                for fn in listeners:
                    fn(msg)
        except BaseException:
            for e in entries[handed:]:  # the frames this instant did not send
                self.sent[e] -= 1
            raise
        return sent

    def _refused(self, e: int, exc: can.CanOperationError) -> None:
        if self.send_errors == 0:
            log.warning("CAN send failed (counted, not raised from now on): %s", exc)
        self.send_errors += 1
        self.sent[e] -= 1
