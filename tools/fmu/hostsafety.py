"""What the slave does so that pythonfmu 0.7's FMI layer never crashes the process hosting it.

pythonfmu 0.7.0 packs its FMI layer prebuilt (``binaries/linux64/<id>.so``, the C++ of
PythonFMU's ``pythonfmu-export``). Three of its faults reach the host; each is balanced here,
from the Python side, without touching the binary.

1. Process exit (issue 23: ``corrupted double-linked list``, SIGABRT, after
   ``fmpy.simulate_fmu`` returned). The layer keeps its interpreter guard in a namespace-scope
   ``std::shared_ptr<PyState>`` and resets it in a library destructor
   (``__attribute__((destructor))`` -> ``finalizePythonInterpreter``). The library has
   STB_GNU_UNIQUE symbols (libstdc++'s regex statics), so glibc never unloads it on
   ``dlclose`` (fmpy's ``freeLibrary``); it is finalized with the process, where ``exit`` runs
   the ``shared_ptr``'s C++ destructor first (``__cxa_atexit``: the ``PyState`` and its control
   block are freed) and ``_dl_fini`` the library destructor after it, which resets the
   destroyed pointer: an atomic decrement of the freed block's use count (its offset 8, glibc's
   ``bk`` link or tcache key). Whether glibc notices (``corrupted double-linked list``,
   ``corrupted unsorted chunks``, a SIGSEGV through the freed vtable) depends on the heap at
   exit: fresh processes running this ECU through ``simulate_fmu`` or a plain ``FMU2Slave``
   aborted in about half the runs (``tools.fmu.soak``), a trivial pythonfmu FMU almost never.
   ``guard_library_exit`` calls the library's own ``finalizePythonInterpreter`` from a
   Python ``atexit`` handler, which runs in ``Py_FinalizeEx``, before the C exit handlers: the
   pointer is then empty when its destructor and the library's reset run, and both do nothing.
   In a Python host the guard only joins a thread that ended at instantiation (the layer starts
   no interpreter of its own where one runs); where the layer itself started Python (the main
   Python thread is not the process's first thread) the reset would finalize the interpreter,
   so nothing is done there.
2. When a Python call raises, the layer releases its references to the instance, its log
   queue and its class, and releases them again in ``fmi2FreeInstance`` (a use after free: the
   SIGSEGV of a bad value reference). ``fmi_entry`` keeps one more reference to each on every
   failing FMI call (``keep_on_failure``); ``GuardedSlave`` routes every method the layer calls
   through it and checks value references before pythonfmu's tables are read.
3. On each instantiation it runs the slave script again in the module's namespace and releases
   one reference to that namespace it never took: ``pin_namespace``.

pythonfmu 0.7 turns a Python exception into fmi2Fatal and a ``do_step`` returning False into
fmi2Discard; fmi2Error cannot be returned from Python.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from tools.fmu import require_pythonfmu

pythonfmu = require_pythonfmu()
Fmi2Causality = pythonfmu.Fmi2Causality
Real, Integer, Boolean, String = (
    pythonfmu.Real,
    pythonfmu.Integer,
    pythonfmu.Boolean,
    pythonfmu.String,
)
F = TypeVar("F", bound=Callable[..., Any])
FINALIZE = "finalizePythonInterpreter"  # exported by pythonfmu 0.7's layer (extern "C")
LIB_DIR = ("binaries", "linux64")  # where the FMU keeps the layer this guard is for

_PINNED: list[dict[str, Any]] = []
_FAILED: list[Any] = []
_LIBS: dict[str, Any] = {}  # library path -> its finalizePythonInterpreter


class FmuError(Exception):
    """A user's mistake: its text is the one sentence pythonfmu logs (it logs the repr)."""

    def __repr__(self) -> str:
        return str(self)


def pin_namespace(namespace: dict[str, Any]) -> None:
    """Keep one more reference to the slave script's namespace; the script calls this.

    pythonfmu 0.7's FMI layer, on each instantiation, runs the script once more in the
    module's namespace and then releases one reference to that namespace that it never
    took: without a reference for each run the namespace is freed under the module (the
    second instance finds ``module has no attribute 'VecuEcu'``, the process may crash).
    """
    _PINNED.append(namespace)


def keep_on_failure(slave: Any) -> None:
    """Keep one more reference to a slave whose FMI call is about to raise (fault 2)."""
    _FAILED.extend((slave, slave.log_queue, type(slave)))


def fmi_entry(method: F) -> F:
    """A method the FMI layer calls: on any exception, ``keep_on_failure`` once per call."""

    @functools.wraps(method)
    def call(self: Any, *args: Any) -> Any:
        if self._in_fmi_call:  # called from another entry: the outer one keeps
            return method(self, *args)
        self._in_fmi_call = True
        try:
            return method(self, *args)
        except BaseException:
            keep_on_failure(self)
            raise
        finally:
            self._in_fmi_call = False

    return call  # type: ignore[return-value]


def _host_started_python() -> bool:
    """Whether the interpreter runs on the process's first thread (a Python host), not on a
    thread the FMI layer started to host an interpreter of its own."""
    return threading.main_thread().native_id == os.getpid()


def _finalize_all() -> None:
    for finalize in _LIBS.values():
        finalize()


def guard_library_exit(resources: str | None) -> None:
    """Register the FMU's layer for ``finalizePythonInterpreter`` at interpreter exit (fault 1).

    Only a layer already loaded from ``<resources>/../binaries/linux64`` is taken
    (``RTLD_NOLOAD``: never a second copy); anything unexpected leaves the host as it was.
    """
    if not resources or not sys.platform.startswith("linux") or not _host_started_python():
        return
    folder = Path(resources).parent.joinpath(*LIB_DIR)
    try:
        libs = sorted(folder.glob("*.so"))
    except OSError:
        return
    for so in libs:
        key = str(so.resolve())
        if key in _LIBS:
            continue
        try:
            lib = ctypes.CDLL(key, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
            finalize = getattr(lib, FINALIZE)
        except (OSError, AttributeError):
            continue
        finalize.restype, finalize.argtypes = None, []
        if not _LIBS:
            atexit.register(_finalize_all)
        _LIBS[key] = finalize


def check_refs(slave: Any, vrs: list[int], kind: type, setting: bool = False) -> None:
    """FmuError naming the first value reference that is not a ``kind`` variable of ``slave``
    (or, when ``setting``, one that cannot be set)."""
    for vr in vrs:
        var = slave.vars.get(vr)
        if var is None:
            raise FmuError(
                f"value reference {vr} is not a variable of this FMU (it has 0 .. "
                f"{len(slave.vars) - 1}); take the references from modelDescription.xml"
            )
        if not isinstance(var, kind):
            raise FmuError(
                f"value reference {vr} is {var.name}, of type {type(var).__name__}, not "
                f"{kind.__name__}; call the get or set function of its type"
            )
        if setting and (var.causality == Fmi2Causality.output or var.setter is None):
            raise FmuError(f"value reference {vr} is {var.name}, an output; it cannot be set")


def _getter(name: str, kind: type) -> Callable[..., Any]:
    """The FMI get function ``name`` of ``kind`` variables, its references checked first."""

    @fmi_entry
    def get(self: Any, vrs: list[int]) -> list[Any]:
        check_refs(self, vrs, kind)
        return getattr(pythonfmu.Fmi2Slave, name)(self, vrs)

    get.__name__ = name
    return get


def _setter(name: str, kind: type) -> Callable[..., Any]:
    """The FMI set function ``name`` of ``kind`` variables, its references checked first."""

    @fmi_entry
    def set_(self: Any, vrs: list[int], values: list[Any]) -> None:
        check_refs(self, vrs, kind, setting=True)
        getattr(pythonfmu.Fmi2Slave, name)(self, vrs, values)

    set_.__name__ = name
    return set_


class GuardedSlave(pythonfmu.Fmi2Slave):
    """``Fmi2Slave`` whose every FMI entry keeps its references when it raises (fault 2) and
    refuses an unknown or mistyped value reference with one sentence."""

    _in_fmi_call = False

    get_real = _getter("get_real", Real)
    get_integer = _getter("get_integer", Integer)
    get_boolean = _getter("get_boolean", Boolean)
    get_string = _getter("get_string", String)
    set_real = _setter("set_real", Real)
    set_integer = _setter("set_integer", Integer)
    set_boolean = _setter("set_boolean", Boolean)
    set_string = _setter("set_string", String)

    @fmi_entry
    def setup_experiment(self, *args: Any) -> Any:
        return super().setup_experiment(*args)

    @fmi_entry
    def enter_initialization_mode(self) -> Any:
        return super().enter_initialization_mode()

    @fmi_entry
    def _get_fmu_state(self) -> dict[str, Any]:
        return super()._get_fmu_state()

    @fmi_entry
    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        super()._set_fmu_state(state)
