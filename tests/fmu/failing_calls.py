"""A fresh host process making the FMU's failing FMI calls (run by test_fmu_host_safety).

    PYTHONMALLOC=debug python -X faulthandler tests/fmu/failing_calls.py FMU

Each sequence runs on an instance of its own (``FmuInstance``: instantiate ... freeInstance):
every FMI call that raises in the slave makes pythonfmu 0.7's layer release its references
to the instance, its log queue and its class (``tools.fmu.hostsafety``, fault 2). The child
keeps each call as (call, FMI status, the last line of the message the FMU logged with it)
and whether the Python instance was gone after freeInstance and a collection (a weak
reference: nothing kept too much). It prints one JSON line and exits through the
interpreter's normal finalization, where a reference released too often shows (a signal:
-11 SIGSEGV; the debug allocator fills freed memory, so a use after free cannot go unseen).
"""

from __future__ import annotations

import gc
import json
import math
import sys
import weakref
from collections.abc import Callable
from typing import Any

from fmpy.fmi1 import FMICallException

from vecu.tools.fmu.build import MODEL_IDENTIFIER
from vecu.tools.fmu.cosim import FmuInstance

STEPS = 3  # doSteps before the bad references: the reported SIGSEGV came after a run


def _slaves() -> list[Any]:
    """The Python slave instances alive in this process (the layer made them)."""
    return [o for o in gc.get_objects() if type(o).__name__ == MODEL_IDENTIFIER]


def _call(fmu: FmuInstance, what: str, call: Callable[[], Any]) -> dict[str, Any]:
    """One FMI call: its status (0 when it returned) and the last line the FMU logged."""
    seen = len(fmu.messages)
    try:
        call()
        status = 0
    except FMICallException as exc:
        status = int(exc.status)
    texts = [text.splitlines()[-1] for _, text in fmu.messages[seen:] if text]
    return {"call": what, "status": status, "text": texts[-1] if texts else ""}


def _ready(fmu: FmuInstance) -> None:
    fmu.initialize()
    for name in fmu.names("input", False):
        fmu.set(name, 0)


def bad_references(fmu: FmuInstance) -> list[dict[str, Any]]:
    """Three refused calls on one instance (the issue's SIGSEGV at freeInstance)."""
    _ready(fmu)
    sl = fmu.slave
    outs = fmu.vr(fmu.names("output", False, "Real"))
    for k in range(STEPS):
        fmu.step(k * 0.01)
        sl.getReal(outs)
    real = fmu.vars["IMU_ACCEL_YAW.AX"].valueReference
    bad = max(v.valueReference for v in fmu.vars.values()) + 1000
    return [
        _call(fmu, "getReal unknown", lambda: sl.getReal([bad])),
        _call(fmu, "getInteger of a Real", lambda: sl.getInteger([real])),
        _call(fmu, "setReal of an output", lambda: sl.setReal(outs[:1], [1.0])),
    ]


def out_of_range(fmu: FmuInstance) -> list[dict[str, Any]]:
    """A set outside the DBC's range before initialization (the in-process test's case)."""
    return [_call(fmu, "setReal out of range", lambda: fmu.set("IMU_ACCEL_YAW.YAW_RATE", 7.0))]


def bad_step(fmu: FmuInstance) -> list[dict[str, Any]]:
    """A doStep that raises: a step other than the ECU's 10 ms cycle."""
    _ready(fmu)
    return [_call(fmu, "doStep of 20 ms", lambda: fmu.step(0.0, 0.02))]


def bad_parameter(fmu: FmuInstance) -> list[dict[str, Any]]:
    """An exitInitializationMode that raises (theta set out of range at start)."""
    return [_call(fmu, "exitInitializationMode", fmu.initialize)]


def discarded_step(fmu: FmuInstance) -> list[dict[str, Any]]:
    """The control: a refused step is fmi2Discard, raises nothing, releases nothing."""
    _ready(fmu)
    return [
        _call(fmu, "doStep of NaN s", lambda: fmu.step(0.0, math.nan)),
        _call(fmu, "doStep of 10 ms", lambda: fmu.step(0.0)),
    ]


# name -> (the start values of its instance, the calls)
SEQUENCES: dict[str, tuple[dict[str, Any], Callable[[FmuInstance], list[dict[str, Any]]]]] = {
    "bad_references": ({}, bad_references),
    "out_of_range": ({}, out_of_range),
    "bad_step": ({}, bad_step),
    "bad_parameter": ({"theta": 0.5}, bad_parameter),
    "discarded_step": ({}, discarded_step),
}


def run(fmu_path: str, name: str) -> dict[str, Any]:
    start, sequence = SEQUENCES[name]
    before = {id(o) for o in _slaves()}
    fmu = FmuInstance(fmu_path, log=True, **start)
    (slave,) = [o for o in _slaves() if id(o) not in before]
    alive = weakref.ref(slave)
    del slave  # only the layer and the instance's own cycles hold it now
    try:
        calls = sequence(fmu)
    finally:
        fmu.close()  # freeInstance only after a fatal status (FmuInstance.failed)
    gc.collect()
    return {"calls": calls, "freed": alive() is None}


def main() -> None:
    fmu_path = sys.argv[1]
    seen = {name: run(fmu_path, name) for name in SEQUENCES}
    print(json.dumps(seen), flush=True)


if __name__ == "__main__":
    main()
