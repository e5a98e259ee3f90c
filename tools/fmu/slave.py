"""The FMI 2.0 co-simulation slave: one ``doStep`` of 10 ms is one cycle of the ECU.

    doStep(t, 0.01):
        signal port set: the input signals -> the plant's contract encoder
                         (``plant.contract.encoder``: DBC quantization, E2E header) -> frames
        bus port set:    each input message whose ``count`` moved -> its bytes as a frame
        frames -> ``MemoryBus`` -> ``ObserverEcu.step(t)`` (drain -> validate -> observe ->
        encode -> transmit: the cycle of ``vecu ecu`` and ``vecu run``, unchanged)
        the ECU's frames -> bus outputs (bytes, count) and, decoded by the ECU's own codec
        as a receiver on the bus would (E2E checked), the signal outputs

The signal inputs are encoded with the plant's encoder, the one that makes the input
frames of ``vecu run``: the ECU then sees the same bytes on either port set, and no part
of the ECU is bypassed or written twice. What the ECU sends at t is its estimate for
t + 10 ms (``tools.rig.embedded.ALIGN_CYCLES``): the outputs after ``doStep(t, h)`` belong to
t + h, the FMI meaning.

Bad use is one sentence in the FMU's log with an FMI error status (pythonfmu 0.7 turns a
Python exception into fmi2Fatal, logged as ``Fatal py exception encountered: [call]
PyObject_CallMethod`` and then the sentence): a parameter set that does not load, an
unknown mode or port set, theta out of range (at exitInitializationMode); an input of the
chosen port set never set before the first doStep; a communication step other than 10 ms;
an input outside its DBC range (a quality outside 0 .. 3, a byte outside 0 .. 255, a
physical value beyond the range by more than half an LSB; NaN is the invalid value of a
Real input); a value reference that is not a variable of the FMU or not of the call's type.
A step that cannot be carried out is refused with fmi2Discard (``do_step`` returns False;
pythonfmu 0.7 has no fmi2Error from Python) and one sentence logged with that status,
nothing computed, the instance usable: a step size or point that is not finite, a step
size not positive, a point before the end of the last step (time going backwards).
The instance never crashes its host: ``tools.fmu.hostsafety``. Its variables (registration,
range checks, the model description) are ``tools.fmu.variables``; this module is the cycle.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import can
import numpy as np

from vecu import dbc
from vecu.common import dbcfiles
from vecu.common.errors import ConfigError
from vecu.ecu.observer import load_params
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.plant.contract import dbcfile
from vecu.plant.contract.encoder import Encoder
from vecu.tools.buses.memory import MemoryBus
from vecu.tools.cli.modes import CHOICES, resolve_mode
from vecu.tools.fmu import CONFIG_FILE, PARAMS_DIR, require_pythonfmu
from vecu.tools.fmu.hostsafety import (  # noqa: F401  (pin_namespace: the slave script's import)
    fmi_entry,
    guard_library_exit,
    pin_namespace,
)
from vecu.tools.fmu.variables import SlaveVariables

pythonfmu = require_pythonfmu()  # the slave's base class: needed when this module loads
Fmi2Status = pythonfmu.enums.Fmi2Status
STEP_S = ECU_CYCLE_NS / 1e9  # [s] the communication step: one ECU cycle
STEP_TOL_S = 1e-9  # [s] a step this close to 10 ms is 10 ms
PORT_SETS = ("signal", "bus")
THETA_RANGE = (1.0, 1000.0)  # [1/s] as ecu.observer.params checks it


def read_config(resources: str | None) -> dict[str, str]:
    """The build's defaults packed in resources/ (the shipped ones without a build)."""
    cfg = {"params": "cr_vehicle2", "mode": "auto"}
    if resources:
        f = Path(resources) / CONFIG_FILE
        if f.is_file():
            cfg.update(json.loads(f.read_text(encoding="utf-8")))
    return cfg


class EcuSlave(SlaveVariables):
    """The vecu observer ECU, one 10 ms cycle per communication step."""

    author = "vecu"
    description = (
        "vecu observer ECU (Ouahi & Saka tire-force / wheel-torque observer): signal-level "
        "and bus-level ports, 10 ms communication step"
    )
    default_experiment = pythonfmu.DefaultExperiment(start_time=0.0, step_size=STEP_S)

    def __init__(self, **kwargs: Any) -> None:
        with dbcfiles.uncached():  # nothing made here outlives the instance (common.dbcfiles)
            self._construct(**kwargs)

    def _construct(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        guard_library_exit(self.resources)  # the host's exit (tools.fmu.hostsafety, fault 1)
        cfg = read_config(self.resources)
        self.params = str(cfg["params"])
        self.mode = str(cfg["mode"])
        self.port_set = PORT_SETS[0]
        self.theta = 100.0
        # a set that does not load is told at exitInitializationMode (a master may fix it)
        with contextlib.suppress(ConfigError):
            self.theta = float(load_params(self._params_path(self.params)).theta)
        self._theta_set = False
        self.ecu: ObserverEcu | None = None
        self.bus: MemoryBus | None = None
        self._t_end: float | None = None  # [s] end of the last step carried out
        self._register_variables()

    # --- FMI calls ------------------------------------------------------------------------
    def _params_path(self, name: str) -> str:
        if self.resources:
            packed = Path(self.resources) / PARAMS_DIR / f"{name}.toml"
            if packed.is_file():
                return str(packed)
        return name

    @fmi_entry
    def exit_initialization_mode(self) -> None:
        with dbcfiles.uncached():
            self._initialize()

    def _initialize(self) -> None:
        if self.port_set not in PORT_SETS:
            raise self._fail(f"parameter port_set is {self.port_set!r}; give signal or bus")
        if self.mode not in CHOICES:
            raise self._fail(f"parameter mode is {self.mode!r}; give one of {', '.join(CHOICES)}")
        lo, hi = THETA_RANGE
        if self._theta_set and not lo <= self.theta <= hi:
            raise self._fail(f"parameter theta is {self.theta:g} 1/s; give {lo:g} .. {hi:g} 1/s")
        path = self._params_path(self.params)
        try:
            vehicle = load_params(path)
            mode = resolve_mode(self.mode, path)
            self.bus = MemoryBus()
            self.ecu = ObserverEcu(self.bus, params=path, mode=mode, publish_timing=False)
        except ConfigError as exc:
            raise self._fail(f"parameter params: {exc}") from None
        if self._theta_set:
            self.ecu.params = dataclasses.replace(vehicle, theta=self.theta)
            self.ecu.p[:] = self.ecu.params.to_array()  # in place: the cycle's bundle holds p
        self.ecu.warm_up()
        self._prepare_frames()

    def _prepare_frames(self) -> None:
        enc = Encoder(dbcfile.load(dbc.path(dbc.INPUTS)))
        self._enc = enc
        names = [p.name.split(".", 1) for p in self.table.signal_inputs]
        self._enc_slots = np.array([enc.signal_slot(m, s) for m, s in names], dtype=np.int64)
        self._enc_msgs = sorted({enc.message_index(m) for m, _ in names})
        # data is the encoder's own bytearray (encode fills it), as the plant's broadcaster
        self._sig_msgs = [
            can.Message(arbitration_id=enc.frame_id[mi], is_extended_id=enc.is_extended[mi],
                        dlc=enc.length[mi], data=enc.frames[mi])
            for mi in self._enc_msgs
        ]  # fmt: skip
        ic = self.ecu.inputs
        self._bus_msgs = [
            can.Message(arbitration_id=int(ic.frame_id[mi]), is_extended_id=False,
                        dlc=int(ic.length[mi]), data=bytearray(int(ic.length[mi])))
            for mi in range(len(ic.message_names))
        ]  # fmt: skip
        self._bus_fed = np.zeros(len(self._bus_msgs), dtype=np.int64)
        self._checked = False

    def _check_inputs(self) -> None:
        missing = sorted(self._unset[self.port_set])
        if missing:
            more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
            raise self._fail(
                f"input {missing[0]}{more} of the {self.port_set} port set was never set "
                "before the first step; connect every input of that set"
            )
        self._checked = True

    @fmi_entry
    def do_step(self, current_time: float, step_size: float) -> bool:
        refused = self._refused(current_time, step_size)
        if refused:  # fmi2Discard: nothing computed, the master may step again
            self.log(refused, Fmi2Status.discard)
            return False
        self._step(current_time, step_size)
        self._t_end = current_time + step_size
        return True

    def _refused(self, t: float, h: float) -> str | None:
        """The sentence refusing a step that cannot be carried out, None for a good one."""
        if not math.isfinite(h) or h <= 0.0:
            return f"the communication step size is {h:g} s; give {STEP_S:g} s"
        if not math.isfinite(t):
            return f"the communication point is {t:g} s; give a finite time"
        end = self._t_end
        if end is not None and t < end - STEP_TOL_S:
            return (
                f"the communication point {t:.9g} s is before the end of the last step "
                f"({end:.9g} s): time cannot go backwards; step on from {end:.9g} s"
            )
        return None

    def _step(self, current_time: float, step_size: float) -> None:
        if abs(step_size - STEP_S) > STEP_TOL_S:
            raise self._fail(
                f"the communication step is {step_size * 1e3:g} ms but the ECU runs a "
                f"{STEP_S * 1e3:g} ms cycle; set the master's step size to {STEP_S:g} s"
            )
        if self.ecu is None or self.bus is None:
            raise self._fail("doStep before exitInitializationMode; initialize the FMU first")
        if not self._checked:
            self._check_inputs()
        t_ns = round(current_time * 1e9)
        bus = self.bus
        if self.port_set == "signal":
            self._enc.values[self._enc_slots] = self._sig_in
            for mi, msg in zip(self._enc_msgs, self._sig_msgs, strict=True):
                self._enc.encode(mi)
                msg.timestamp = current_time
                bus.put(msg)
        else:
            for mi, msg in enumerate(self._bus_msgs):
                if self._bus_count[mi] != self._bus_fed[mi]:
                    self._bus_fed[mi] = self._bus_count[mi]
                    msg.data[:] = bytes(self._bus_bytes[mi, : msg.dlc].astype(np.uint8))
                    msg.timestamp = current_time
                    bus.put(msg)
        self.ecu.step(t_ns)
        rx = self._rx
        for msg in bus.sent:
            mi = rx.index_of_id(msg.arbitration_id)
            n = len(msg.data)
            self._tx_bytes[mi, :n] = np.frombuffer(msg.data, dtype=np.uint8)
            self._tx_count[mi] += 1
            rx.decode(mi, msg.data, t_ns)
        bus.sent.clear()

    @fmi_entry
    def terminate(self) -> None:
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None

    def after_fatal(self) -> None:
        # freeInstance alone may follow (no terminate): shut down, or python-can logs "not
        # properly shut down" when the freed instance goes; kept, for a host that steps on
        if self.bus is not None:
            self.bus.shutdown()
