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
The instance never crashes its host: ``tools.fmu.hostsafety``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import can
import numpy as np

from vecu import dbc
from vecu.common import dbcfiles
from vecu.common.errors import ConfigError
from vecu.ecu.com.layout import F_OFFSET, F_SCALE, S_HAS_INVALID, S_INVALID, S_RAW_MAX, S_RAW_MIN
from vecu.ecu.observer import load_params
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.plant.contract import dbcfile
from vecu.plant.contract.encoder import Encoder
from vecu.tools.buses.memory import MemoryBus
from vecu.tools.cli.modes import CHOICES, resolve_mode
from vecu.tools.fmu import CONFIG_FILE, PARAMS_DIR, require_pythonfmu
from vecu.tools.fmu import ports as P
from vecu.tools.fmu.hostsafety import (  # noqa: F401  (pin_namespace: the slave script's import)
    Boolean,
    FmuError,
    GuardedSlave,
    Integer,
    Real,
    String,
    fmi_entry,
    guard_library_exit,
    pin_namespace,
)

pythonfmu = require_pythonfmu()  # the slave's base class: needed when this module loads
Fmi2Causality, Fmi2Variability = pythonfmu.Fmi2Causality, pythonfmu.Fmi2Variability
Fmi2Status = pythonfmu.enums.Fmi2Status
STEP_S = ECU_CYCLE_NS / 1e9  # [s] the communication step: one ECU cycle
STEP_TOL_S = 1e-9  # [s] a step this close to 10 ms is 10 ms
PORT_SETS = ("signal", "bus")
THETA_RANGE = (1.0, 1000.0)  # [1/s] as ecu.observer.params checks it
_TYPES = {P.REAL: Real, P.INTEGER: Integer, P.BOOLEAN: Boolean}


def read_config(resources: str | None) -> dict[str, str]:
    """The build's defaults packed in resources/ (the shipped ones without a build)."""
    cfg = {"params": "cr_vehicle2", "mode": "auto"}
    if resources:
        f = Path(resources) / CONFIG_FILE
        if f.is_file():
            cfg.update(json.loads(f.read_text(encoding="utf-8")))
    return cfg


def input_range(codec: Any, k: int) -> tuple[float, float, bool, str]:
    """(lo, hi, NaN allowed, the range as text) of input signal ``k``: the DBC's raw range in
    physical units, widened by half an LSB (what the encoder rounds into it)."""
    lay = codec.layout
    scale, offset = lay.sig_f[k, F_SCALE], lay.sig_f[k, F_OFFSET]
    a, b = sorted(float(r) * scale + offset for r in lay.sig_i[k, [S_RAW_MIN, S_RAW_MAX]])
    nan_ok = bool(lay.sig_i[k, S_HAS_INVALID])
    unit = f" {lay.units[k]}" if lay.units[k] else ""
    text = f"{a:g} .. {b:g}{unit}" + (" (NaN: invalid)" if nan_ok else "")
    if P.is_integer_signal(codec, k):
        return a, b, False, text
    return a - 0.5 * abs(scale), b + 0.5 * abs(scale), nan_ok, text


class EcuSlave(GuardedSlave):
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
        self._rx = P.output_codec()  # a receiver of the ECU's frames (the ECU's own codec)
        self._rx.values[:] = math.nan  # nothing received before the first step
        inputs = P.input_codec()
        self.table = P.port_table(inputs, self._rx)
        self._ranges = [input_range(inputs, p.slot) for p in self.table.signal_inputs]
        self._t_end: float | None = None  # [s] end of the last step carried out
        self._units: dict[str, str] = {}
        self._register_parameters()
        self._register_inputs()
        self._register_outputs()

    # --- variables ------------------------------------------------------------------------
    def _param(self, var: Any, attr: str, convert: Any) -> None:
        var.setter = lambda v: self._set_param(attr, convert(v))
        var.getter = lambda: getattr(self, attr)
        self.register_variable(var)

    def _set_param(self, attr: str, value: Any) -> None:
        setattr(self, attr, value)
        if attr == "theta":
            self._theta_set = True

    def _register_parameters(self) -> None:
        kw = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.fixed}
        self._param(
            String("params", description="vehicle parameter set: a packed or shipped name, "
                   "or the path of a TOML file", **kw), "params", str,
        )  # fmt: skip
        self._param(
            String("mode", description="observer mode: " + " | ".join(CHOICES), **kw),
            "mode",
            str,
        )
        self._param(
            Real("theta", description="high-gain tuning theta of the paper and extended "
                 "modes (default: the vehicle set's)", **kw), "theta", float,
        )  # fmt: skip
        self._units["theta"] = "1/s"
        self._param(
            String("port_set", description="inputs read: signal (physical values) or bus "
                   "(frame bytes); both output sets are always written", **kw),
            "port_set", str,
        )  # fmt: skip

    def _register_inputs(self) -> None:
        t = self.table
        self._sig_in = np.zeros(len(t.signal_inputs))
        n_in = len({p.message for p in t.bus_inputs})
        self._bus_bytes = np.zeros((n_in, 8), dtype=np.int64)
        self._bus_count = np.zeros(n_in, dtype=np.int64)
        self._unset: dict[str, set[str]] = {"signal": set(), "bus": set()}
        for i, port in enumerate(t.signal_inputs):
            self._add(port, getter=lambda i=i: self._sig_in[i],
                      setter=lambda v, i=i, n=port.name: self._set_signal(i, n, v))  # fmt: skip
            self._unset["signal"].add(port.name)
        for port in t.bus_inputs:
            mi, b, n = port.message, port.byte, port.name
            if b == P.COUNT:
                get = lambda mi=mi: int(self._bus_count[mi])  # noqa: E731
                put = lambda v, mi=mi, n=n: self._set_count(mi, n, v)  # noqa: E731
            else:
                get = lambda mi=mi, b=b: int(self._bus_bytes[mi, b])  # noqa: E731
                put = lambda v, mi=mi, b=b, n=n: self._set_byte(mi, b, n, v)  # noqa: E731
            self._add(port, getter=get, setter=put)
            self._unset["bus"].add(n)

    def _register_outputs(self) -> None:
        rx = self._rx
        n_out = len(rx.message_names)
        self._tx_bytes = np.zeros((n_out, 8), dtype=np.int64)
        self._tx_count = np.zeros(n_out, dtype=np.int64)
        for port in self.table.signal_outputs:
            k = port.slot
            if port.validity:
                get = lambda k=k: not math.isnan(rx.values[k])  # noqa: E731
            elif port.kind == P.INTEGER:
                get = lambda k=k: self._integer_output(k)  # noqa: E731
            else:
                get = lambda k=k: float(rx.values[k])  # noqa: E731
            self._add(port, getter=get)
        for port in self.table.bus_outputs:
            mi, b = port.message, port.byte
            if b == P.COUNT:
                get = lambda mi=mi: int(self._tx_count[mi])  # noqa: E731
            else:
                get = lambda mi=mi, b=b: int(self._tx_bytes[mi, b])  # noqa: E731
            self._add(port, getter=get)

    def _add(self, port: P.Port, getter: Any, setter: Any = None) -> None:
        causality = Fmi2Causality.input if port.causality == P.INPUT else Fmi2Causality.output
        cls = _TYPES[port.kind]
        var = cls(port.name, causality=causality, variability=Fmi2Variability.discrete,
                  description=port.description, getter=getter, setter=setter)  # fmt: skip
        self.register_variable(var)
        if port.unit:
            self._units[port.name] = port.unit

    def _fail(self, text: str) -> FmuError:
        return FmuError(text)  # raised inside an ``fmi_entry``: it keeps the references

    def _integer_output(self, k: int) -> int:
        v = self._rx.values[k]
        if math.isnan(v):  # sent as its invalid raw (LSB 1, offset 0: the raw is the value)
            return int(self._rx.layout.sig_i[k, S_INVALID])
        return round(float(v))

    # --- setters --------------------------------------------------------------------------
    def _set_signal(self, i: int, name: str, v: float) -> None:
        lo, hi, nan_ok, text = self._ranges[i]
        if not (lo <= v <= hi or (nan_ok and math.isnan(v))):
            raise self._fail(f"input {name} = {v:g} is outside its DBC range; give {text}")
        self._sig_in[i] = v
        self._unset["signal"].discard(name)

    def _set_byte(self, mi: int, b: int, name: str, v: int) -> None:
        if not 0 <= int(v) <= 255:
            raise self._fail(f"input {name} = {int(v)} is not a byte; give 0 .. 255")
        self._bus_bytes[mi, b] = int(v)
        self._unset["bus"].discard(name)

    def _set_count(self, mi: int, name: str, v: int) -> None:
        self._bus_count[mi] = int(v)
        self._unset["bus"].discard(name)

    # --- model description -----------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's description plus the DBC's units and the initial unknowns."""
        root = super().to_xml(model_options or {})
        units = sorted(set(self._units.values()))
        defs = Element("UnitDefinitions")
        for u in units:
            SubElement(defs, "Unit", {"name": u})
        cosim = list(root).index(root.find("CoSimulation"))
        root.insert(cosim + 1, defs)
        for sv in root.iter("ScalarVariable"):
            unit = self._units.get(sv.get("name", ""))
            if unit:
                sv[0].set("unit", unit)
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for u in outputs:
                SubElement(initial, "Unknown", dict(u.attrib))
        return root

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
