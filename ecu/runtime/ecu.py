"""The observer ECU: owns the buffers, drains the bus, runs the compiled cycle, transmits.

    ecu = ObserverEcu(bus, params="cr_vehicle2")
    ecu.step(now_ns)          # one 10 ms cycle: drain RX -> validate -> observe -> encode -> TX

``step`` is the fixed sequence of CONVENTIONS 7. The bus is injected (any
``can.BusABC``); the ECU never builds one.

Receive stamps and the cycle's deadline: ``receive(now_ns)`` stages what is waiting on the
bus with the time of the call as each frame's arrival [ns on the caller's clock] (an RX
interrupt would stamp it so; a caller that wants the senders' phases calls it as frames
come, ``tools.rig.embedded`` at each of the plant's send instants, ``loop.run_realtime`` every
``POLL_NS`` while learning); ``step(now_ns)`` receives the rest and runs the cycle on every
frame staged since the last step (the next receive empties the stage). Over the first
frames ``rx_phase`` (``clock.BurstPhase``) learns each input stream's arrival phase, and
``cycle_phase_ns`` says where the cycle's deadline goes (modulo 10 ms on that clock) so
that the IMU and steering frames that come after the wheel speeds of an instant meet them
in one cycle; the caller places its deadlines there (the ECU never waits itself).

Everything ``step`` touches is preallocated in ``__init__``: the receive stage, the codecs'
value arrays, one ``can.Message`` per output message whose ``data`` bytearray is refilled
in place (each frame has its message's length in the output DBC, at most 8 bytes).
Bus errors on receive or send are counted and survived; the loop keeps its period.
Timing of the cycle is measured with ``time.perf_counter_ns`` (never wall clock).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import can
import numpy as np

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.ecu.com import e2e
from vecu.ecu.com.codec import Codec
from vecu.ecu.com.crc import CRC8_TABLE
from vecu.ecu.com.rxstage import RxStage
from vecu.ecu.observer import MODE_PAPER, load_params, new_input, new_output, new_state
from vecu.ecu.observer.ekf_params import P_K_GRAV
from vecu.ecu.observer.slots import MODE_EKF, MODE_NAMES
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.bundled import cycle_arrays
from vecu.ecu.runtime.clock import BurstPhase
from vecu.ecu.runtime.crosscheck import XF_NAMES
from vecu.ecu.runtime.cycle import run_cycle
from vecu.ecu.runtime.iomap import I_MSG, REQUIRED_INPUTS, REQUIRED_OUTPUTS, build_iomap

log = logging.getLogger(__name__)
WHEELS = ("FL", "FR", "RL", "RR")
_PER_WHEEL = {"C_SPIKES", "C_SPIKE_RUN", "C_SPIKE_UNTIL", "C_INCONSISTENT", "C_INCONSISTENT_CYCLES"}
_TRIPLES = {
    "C_OFFSET_CYCLES": ("gyro", "ay", "ax"),
    "C_QUALITY_CYCLES": ("valid", "degraded", "invalid"),
    "C_XFLAG_CYCLES": XF_NAMES,
    "C_AXLE_FLAG": ("front", "rear"),
}

MAX_DLC = 8  # [bytes] classic CAN; each output message sends its DBC length (<= 8)


class ObserverEcu:
    """The virtual ECU on an injected bus."""

    def __init__(
        self,
        bus: can.BusABC | None,
        params: str | Path = "cr_vehicle2",
        mode: int = MODE_PAPER,
        input_dbc: str | Path | None = None,
        output_dbc: str | Path | None = None,
        stage_capacity: int = 256,
        send_timeout: float = 0.0,
        publish_timing: bool = True,
        imu_gravity: bool | None = None,
        rx_guard_ns: int = 0,
        rx_align: bool = True,
        **config: float,
    ) -> None:
        self.bus = bus
        self.params = load_params(params)
        self.p = self.params.to_array()
        self.mode = int(mode)
        if self.mode not in range(len(MODE_NAMES)):
            raise ConfigError(f"observer mode {mode!r} is not one of 0..{len(MODE_NAMES) - 1}.")
        if self.mode == MODE_EKF and not self.params.has_estimator:
            raise ConfigError(
                f"the ekf mode needs an [estimator] section in the vehicle parameters "
                f"({self.params.name} has none): run `vecu identify` for this vehicle, or use "
                "--mode paper"
            )
        if imu_gravity is not None:
            # the sensor set's accelerometers do (or, a simulated ideal IMU, do not) read the
            # gravity of body roll and pitch: the ekf mode compensates it only if they do
            self.p[P_K_GRAV] = 1.0 if imu_gravity else 0.0
        self.inputs = Codec.from_dbc(input_dbc or dbc.path(dbc.INPUTS), required=REQUIRED_INPUTS)
        self.outputs = Codec.from_dbc(
            output_dbc or dbc.path(dbc.OUTPUTS), required=REQUIRED_OUTPUTS
        )
        self.io = build_iomap(self.inputs, self.outputs)
        self.cfg = s.new_config(G_MODE=float(self.mode), **config)
        self.c = s.new_counters()
        self.c[s.C_RECOVERY_LEFT] = int(self.cfg[s.G_RECOVERY_CYCLES])
        self.x, self.u, self.y = new_state(), new_input(), new_output()
        self.stage = RxStage(stage_capacity)
        # TX rows: one row of MAX_DLC bytes per output message, of which the first
        # ``length`` (the DBC's, 0..8) are the frame; each can.Message has that length
        self.tx_length = [int(n) for n in self.outputs.length]
        n_out = len(self.tx_length)
        self._tx_buf = bytearray(MAX_DLC * n_out)
        self.tx_bytes = np.frombuffer(self._tx_buf, dtype=np.uint8).reshape(n_out, MAX_DLC)
        self._tx_rows = [
            memoryview(self._tx_buf)[MAX_DLC * i : MAX_DLC * i + n]
            for i, n in enumerate(self.tx_length)
        ]
        self.tx_messages = [
            can.Message(arbitration_id=int(fid), is_extended_id=False, dlc=n, data=bytearray(n))
            for fid, n in zip(self.outputs.frame_id, self.tx_length, strict=True)
        ]
        self.send_timeout = send_timeout
        # Lockstep runs must be bit-reproducible: there the measured (wall-clock) cycle time
        # is kept in ``last_step_ns`` but not published in the status frame.
        self.publish_timing = publish_timing
        self.last_step_ns = 0
        self.frame_listeners: list = []  # callables(msg) called with each frame sent (logging)
        self._out_ids = frozenset(int(f) for f in self.outputs.frame_id)
        # input stream (slots.INPUT_MESSAGES order) of each 11-bit ID; the wheel speeds anchor
        id2stream = np.full(2048, -1, dtype=np.int64)
        for m in range(s.N_IN):
            fid = int(self.inputs.frame_id[self.io[I_MSG + m]])
            if 0 <= fid < id2stream.size:
                id2stream[fid] = m
        self._cycle_ran = False  # the stage holds a cycle's frames: the next receive clears
        self.rx_phase = BurstPhase(id2stream, s.N_IN, (s.IN_WSF, s.IN_WSR),
                                   guard_ns=rx_guard_ns, enabled=rx_align)  # fmt: skip
        st, i, o = self.stage, self.inputs, self.outputs
        il, ol = i.layout, o.layout
        # every array of the compiled cycle, bundled once: ``compute`` passes one argument
        self.arrays = cycle_arrays(
            st_ids=st.ids, st_len=st.lengths, st_data=st.data, st_res=st.results,
            in_id2msg=il.id_to_msg, in_msg=il.msg_i, in_sig=il.sig_i, in_sigf=il.sig_f,
            in_val=i.values, in_rx=i.rx,
            out_id2msg=ol.id_to_msg, out_msg=ol.msg_i, out_sig=ol.sig_i, out_sigf=ol.sig_f,
            out_val=o.values, out_bytes=self.tx_bytes, out_ctr=o.tx_counter,
            out_sat=o.saturations,
            crc=CRC8_TABLE, io=self.io, x=self.x, u=self.u, p=self.p, y=self.y, c=self.c,
            cfg=self.cfg,
        )  # fmt: skip

    def reset(self) -> None:
        """Back to the state after construction: counters, receiver state, observer."""
        self.c[:] = 0
        self.c[s.C_RECOVERY_LEFT] = int(self.cfg[s.G_RECOVERY_CYCLES])
        self.inputs.rx[:] = e2e.new_rx_state(self.inputs.rx.shape[0])
        self.inputs.values[:] = 0.0
        self.outputs.values[:] = 0.0
        self.outputs.saturations[:] = 0
        self.outputs.tx_counter[:] = 0
        self.x[:] = 0.0
        self.u[:] = 0.0
        self.y[:] = 0.0
        self.stage.clear()
        self._cycle_ran = False
        self.rx_phase.reset()

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the cycle kernel, then reset.

        Call it before the first real-time deadline: a first compile takes seconds.
        """
        self.stage.clear()
        self.compute(0)
        self.rx_phase.warm_up(self.stage.ids, self.stage.t_ns)
        self.reset()

    # --- the cycle ----------------------------------------------------------------------
    @property
    def cycle_phase_ns(self) -> int | None:
        """[ns] modulo 10 ms on the receive stamps' clock: where the cycle's deadline goes
        after the senders' bursts (None: still learning, or not placed)."""
        return self.rx_phase.deadline_ns

    def drain(self, now_ns: int) -> int:
        """Stage every frame waiting on the bus, on an empty stage (``receive``)."""
        self.stage.clear()
        return self.receive(now_ns)

    def receive(self, now_ns: int) -> int:
        """Stage every frame waiting on the bus, stamped ``now_ns`` (their arrival), after
        those staged since the last cycle (bounded by the stage's capacity); the first
        receive after a cycle empties the stage (it keeps the cycle's frames and verdicts
        until then)."""
        stage, bus = self.stage, self.bus
        if self._cycle_ran:
            stage.clear()
            self._cycle_ran = False
        if bus is None:
            return stage.n
        for _ in range(stage.capacity + 1):
            try:
                msg = bus.recv(0.0)
            except can.CanError as exc:
                self.c[s.C_RX_ERRORS] += 1
                log.debug("receive failed: %s", exc)
                break
            if msg is None:
                break
            if not stage.put(msg, now_ns):
                self.c[s.C_STAGE_OVERFLOW] += 1
                break
        self.c[s.C_ERROR_FRAMES] += stage.error_frames
        stage.error_frames = 0
        return stage.n

    def compute(self, now_ns: int) -> None:
        """Validate, observe and encode, from whatever is staged (compiled).

        One call with the bundle of every array (``ecu.runtime.bundled``): numba wraps
        no array at the call, so it allocates nothing.
        """
        run_cycle(now_ns, self.stage.n, self.arrays)

    def transmit(self) -> int:
        """Send each output frame once; failures are counted, never raised."""
        sent = 0
        c = self.c
        for k, msg in enumerate(self.tx_messages):
            msg.data[:] = self._tx_rows[k]
            try:
                self.bus.send(msg, self.send_timeout)
            except (can.CanError, OSError) as exc:
                c[s.C_TX_ERRORS] += 1
                c[s.C_TX_DEGRADED_UNTIL] = c[s.C_CYCLES] + int(self.cfg[s.G_FLAG_CYCLES])
                log.debug("send of 0x%X failed: %s", msg.arbitration_id, exc)
                continue
            sent += 1
            for fn in self.frame_listeners:
                fn(msg)
        c[s.C_TX_FRAMES] += sent
        return sent

    def step(self, now_ns: int) -> None:
        """One ECU cycle at time ``now_ns`` (monotonic or simulated, integer ns) on every
        frame received since the last one."""
        t0 = time.perf_counter_ns()
        stage = self.stage
        self.receive(now_ns)
        if self.rx_phase.learning:
            self.rx_phase.note(stage.ids, stage.t_ns, stage.n)
        self.compute(now_ns)
        self._cycle_ran = True
        if self.bus is not None:
            self.transmit()
        self.last_step_ns = time.perf_counter_ns() - t0
        if self.publish_timing:
            self.c[s.C_LAST_STEP_NS] = self.last_step_ns

    # --- reading the state (slow, for tools) ----------------------------------------------
    def counters(self) -> dict[str, int]:
        names = [n for n in dir(s) if n.startswith("C_")]
        out = {}
        for n in sorted(names, key=lambda n: getattr(s, n)):
            idx = getattr(s, n)
            if n in (
                "C_AGE",
                "C_TIMEOUTS",
                "C_PLAUSIBILITY",
                "C_INVALIDATIONS",
                "C_RX_THIS_CYCLE",
                "C_BABBLING",
            ):
                for m, name in enumerate(s.INPUT_MESSAGES):
                    out[f"{n[2:].lower()}_{name}"] = int(self.c[idx + m])
            elif n in _PER_WHEEL:
                for k, w in enumerate(WHEELS):
                    out[f"{n[2:].lower()}_{w}"] = int(self.c[idx + k])
            elif n in _TRIPLES:
                for k, part in enumerate(_TRIPLES[n]):
                    out[f"{n[2:].lower()}_{part}"] = int(self.c[idx + k])
            else:
                out[n[2:].lower()] = int(self.c[idx])
        out["fd_frames"] = self.stage.fd_frames  # among unknown_id: CAN FD, not the contract
        out["e2e"] = {
            name: {k: int(self.inputs.rx[mi, k]) for k in range(self.inputs.rx.shape[1])}
            for mi, name in enumerate(self.inputs.message_names)
        }
        return out

    def estimates(self) -> dict[str, float]:
        """The values sent in the last cycle (physical; NaN = sent invalid)."""
        vals = {}
        for mi, name in enumerate(self.outputs.message_names):
            for k in self.outputs.message_slots(mi):
                vals[f"{name}.{self.outputs.layout.signal_names[k][1]}"] = float(
                    self.outputs.values[k]
                )
        return vals
