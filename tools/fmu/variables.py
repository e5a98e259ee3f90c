"""The slave's FMI variables: the parameters, the inputs and outputs of both port sets, the
checks of what a master sets, and the model description's units and initial unknowns.

``SlaveVariables`` is the base of ``tools.fmu.slave.EcuSlave``: it registers every variable of
``tools.fmu.ports`` with its getter and setter over preallocated arrays (``_sig_in``,
``_bus_bytes``/``_bus_count`` in; ``_rx``'s decoded values, ``_tx_bytes``/``_tx_count`` out),
and refuses an input outside its DBC range with one sentence (``FmuError``). What a step
does with them is the slave's.
"""

from __future__ import annotations

import math
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import numpy as np

from vecu.ecu.com.layout import F_OFFSET, F_SCALE, S_HAS_INVALID, S_INVALID, S_RAW_MAX, S_RAW_MIN
from vecu.tools.cli.modes import CHOICES
from vecu.tools.fmu import ports as P
from vecu.tools.fmu import require_pythonfmu
from vecu.tools.fmu.hostsafety import Boolean, FmuError, GuardedSlave, Integer, Real, String

pythonfmu = require_pythonfmu()  # the variables' causality and variability
Fmi2Causality, Fmi2Variability = pythonfmu.Fmi2Causality, pythonfmu.Fmi2Variability
_TYPES = {P.REAL: Real, P.INTEGER: Integer, P.BOOLEAN: Boolean}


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


class SlaveVariables(GuardedSlave):
    """The FMU's variables (module docstring); ``_register_variables`` once, at construction."""

    def _register_variables(self) -> None:
        self._rx = P.output_codec()  # a receiver of the ECU's frames (the ECU's own codec)
        self._rx.values[:] = math.nan  # nothing received before the first step
        inputs = P.input_codec()
        self.table = P.port_table(inputs, self._rx)
        self._ranges = [input_range(inputs, p.slot) for p in self.table.signal_inputs]
        self._units: dict[str, str] = {}
        self._register_parameters()
        self._register_inputs()
        self._register_outputs()

    # --- registration ------------------------------------------------------------------------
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
