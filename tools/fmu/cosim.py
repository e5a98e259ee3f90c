"""Co-simulation of the FMU with FMPy against our plant: the master of the tests and bench.

    with FmuInstance("vecu_ecu.fmu", port_set="bus") as fmu:
        result = cosimulate(fmu, "paper_braking_in_turn", model="twotrack", duration=2.0)

Per 10 ms cycle k at t = k * 10 ms, as ``tools.rig.embedded.EmbeddedRun`` orders it:
    plant.advance_to(t); broadcaster.send_due(t) -> the input frames of t (the plant's
    Broadcaster on a ``MemoryBus``: the plant's encoder, its schedule, its sensor samples)
    signal port set: the physical values the broadcaster encoded -> the FMU's signal inputs
    bus port set:    the frames' bytes and a counter per message  -> the FMU's bus inputs
    fmu.doStep(t, 0.01); the FMU's outputs are read (the ECU's frames of cycle k).
"""

from __future__ import annotations

import contextlib
import ctypes
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vecu import dbc
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.plant.broadcaster import Broadcaster
from vecu.plant.sensors.config import PRESETS
from vecu.plant.sensors.suite import SensorSuite
from vecu.plant.simulator import Simulation
from vecu.tools.buses.memory import MemoryBus

STEP_S = ECU_CYCLE_NS / 1e9


class FmuInstance:
    """One FMPy instance of the FMU, initialized with ``start`` values (names -> values).

    ``log=True`` turns the FMU's logging on and keeps each message as (status, text) in
    ``messages``.
    """

    def __init__(self, fmu: str | Path, log: bool = False, **start: Any) -> None:
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.logging import addLoggerProxy

        self.md = read_model_description(str(fmu))
        self._dir = tempfile.mkdtemp(prefix="vecu-fmu-run-")
        extract(str(fmu), self._dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self._dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="vecu",
        )
        callbacks = None
        if log:

            def keep(env: Any, name: Any, status: int, category: Any, message: bytes) -> None:
                self.messages.append((int(status), message.decode("utf-8", "replace")))

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(keep)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(ctypes.byref(callbacks))
        self._callbacks = callbacks  # kept alive while the FMU may call it
        self._live = False
        self.failed = False
        self.slave.instantiate(loggingOn=log, callbacks=callbacks)
        self._live = True
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in start.items():
            self.set(name, value)

    def _call(self, fn: Any, *args: Any) -> Any:
        """An FMI call; one that fails with fmi2Error or fmi2Fatal leaves the instance for
        freeInstance only (FMI 2.0: after those, terminate must not be called). A refused
        step (fmi2Discard, ``FMICallException.status`` 2) leaves it usable."""
        from fmpy.fmi2 import fmi2Error

        try:
            return fn(*args)
        except Exception as exc:
            if getattr(exc, "status", fmi2Error) >= fmi2Error:
                self.failed = True
            raise

    def initialize(self) -> None:
        self._call(self.slave.exitInitializationMode)

    def step(self, t: float, h: float = STEP_S) -> None:
        self._call(self.slave.doStep, t, h)

    def vr(self, names: list[str]) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def set(self, name: str, value: Any) -> None:
        v = self.vars[name]
        setter = {
            "Real": self.slave.setReal,
            "Integer": self.slave.setInteger,
            "Boolean": self.slave.setBoolean,
            "String": self.slave.setString,
        }[v.type]
        self._call(setter, [v.valueReference], [value])

    def names(self, causality: str, prefix_bus: bool, kind: str | None = None) -> list[str]:
        return [
            v.name
            for v in self.md.modelVariables
            if v.causality == causality
            and v.name.startswith("bus.") == prefix_bus
            and (kind is None or v.type == kind)
        ]

    def close(self) -> None:
        if self._live:
            if not self.failed:
                with contextlib.suppress(Exception):
                    self.slave.terminate()
            with contextlib.suppress(Exception):
                self.slave.freeInstance()
            self._live = False
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


@dataclass
class CosimResult:
    real: dict[str, np.ndarray]  # signal outputs (Real) per cycle
    integer: dict[str, np.ndarray]  # signal outputs (Integer) per cycle
    valid: dict[str, np.ndarray]  # the _VALID outputs per cycle
    frames: dict[str, np.ndarray]  # bus outputs: (cycles, length) bytes per message
    counts: dict[str, np.ndarray]  # bus outputs: frame counters per cycle
    cycles: int


class PlantFeed:
    """The plant, its sensors and its broadcaster on a ``MemoryBus``, as EmbeddedRun wires them."""

    def __init__(self, scenario: str, model: str, seed: int, sensors: str = "realistic") -> None:
        self.sim = Simulation(scenario, model=model, seed=seed)
        self.suite = SensorSuite(PRESETS[sensors](), seed=seed)
        self.sim.add_step_listener(self.suite.on_plant_step)
        self.bus = MemoryBus()
        self.broadcaster = Broadcaster(self.bus, self.suite, dbc.path(dbc.INPUTS), None)
        self.encoder = enc = self.broadcaster.inputs
        self._names = {fid: enc.message_names[i] for i, fid in enumerate(enc.frame_id)}

    def frames_at(self, t_ns: int) -> list[tuple[str, bytes]]:
        """Advance the plant to t and return the input frames due at t (name, payload)."""
        self.sim.advance_to(t_ns)
        self.bus.sent.clear()
        self.broadcaster.send_due(t_ns, self.sim.truth)
        return [(self._names[m.arbitration_id], bytes(m.data)) for m in self.bus.sent]

    def value(self, name: str) -> float:
        """The physical value the broadcaster last encoded for ``MESSAGE.SIGNAL``."""
        msg, sig = name.split(".", 1)
        return float(self.encoder.values[self.encoder.signal_slot(msg, sig)])

    def close(self) -> None:
        self.bus.shutdown()


def cosimulate(
    fmu: FmuInstance,
    scenario: str,
    model: str = "mb",
    seed: int = 0,
    duration: float = 2.0,
    port_set: str = "signal",
) -> CosimResult:
    """Run ``duration`` seconds of the plant with the FMU as its ECU (``fmu`` not yet
    initialized: ``port_set`` is set, then exitInitializationMode)."""
    fmu.set("port_set", port_set)
    fmu.initialize()
    feed = PlantFeed(scenario, model, seed)
    n = round(duration / STEP_S) + 1
    sl = fmu.slave
    sig_real = fmu.names("input", False, "Real")
    sig_int = fmu.names("input", False, "Integer")
    vr_sr, vr_si = fmu.vr(sig_real), fmu.vr(sig_int)
    out_real = fmu.names("output", False, "Real")
    out_int = fmu.names("output", False, "Integer")
    out_bool = fmu.names("output", False, "Boolean")
    bus_out = fmu.names("output", True)
    vr_or, vr_oi, vr_ob, vr_bo = (fmu.vr(x) for x in (out_real, out_int, out_bool, bus_out))
    real, integer = np.zeros((n, len(out_real))), np.zeros((n, len(out_int)), dtype=np.int64)
    valid = np.zeros((n, len(out_bool)), dtype=bool)
    bus = np.zeros((n, len(bus_out)), dtype=np.int64)
    counts = dict.fromkeys(feed.encoder.message_names, 0)
    try:
        for k in range(n):
            t_ns = k * ECU_CYCLE_NS
            frames = feed.frames_at(t_ns)
            if port_set == "signal":
                sl.setReal(vr_sr, [feed.value(x) for x in sig_real])
                sl.setInteger(vr_si, [round(feed.value(x)) for x in sig_int])
            else:
                names, values = [], []
                for msg, data in frames:
                    counts[msg] += 1
                    names += [f"bus.{msg}.byte{b}" for b in range(len(data))]
                    names.append(f"bus.{msg}.count")
                    values += [*data, counts[msg]]
                if names:
                    sl.setInteger(fmu.vr(names), values)
            fmu.step(t_ns / 1e9)
            real[k] = sl.getReal(vr_or)
            integer[k] = sl.getInteger(vr_oi)
            valid[k] = sl.getBoolean(vr_ob)
            bus[k] = sl.getInteger(vr_bo)
    finally:
        feed.close()
    frames_out: dict[str, list[int]] = {}
    count_out: dict[str, np.ndarray] = {}
    for j, name in enumerate(bus_out):
        msg, field = name[len("bus.") :].rsplit(".", 1)
        if field == "count":
            count_out[msg] = bus[:, j]
        else:
            frames_out.setdefault(msg, []).append(j)
    return CosimResult(
        real={x: real[:, j] for j, x in enumerate(out_real)},
        integer={x: integer[:, j] for j, x in enumerate(out_int)},
        valid={x: valid[:, j] for j, x in enumerate(out_bool)},
        frames={m: bus[:, cols] for m, cols in frames_out.items()},
        counts=count_out,
        cycles=n,
    )
