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
   aborted in about half the runs (``tools.bench.fmu_soak``), a trivial pythonfmu FMU almost never.
   ``guard_library_exit`` calls the library's own ``finalizePythonInterpreter`` from a
   Python ``atexit`` handler, which runs in ``Py_FinalizeEx``, before the C exit handlers: the
   pointer is then empty when its destructor and the library's reset run, and both do nothing.
   In a Python host the guard only joins a thread that ended at instantiation (the layer starts
   no interpreter of its own where one runs); where the layer itself started Python (the main
   Python thread is not the process's first thread) the reset would finalize the interpreter,
   so nothing is done there.
2. A failing call (the source is ``PySlaveInstance.cpp``; the shipped binary's machine code
   does the same): when a Python method the layer calls raises, ``handle_py_exception`` ->
   ``cleanPyObject`` releases (``Py_XDECREF``) the layer's references to the instance
   (``pInstance_``), its log queue (``pMessages_``: what ``_get_log_queue`` returned) and
   its class (``pClass_``), one each, and leaves the pointers set; ``fmi2FreeInstance``
   (``~PySlaveInstance`` -> ``cleanPyObject``) releases the three once more. The layer owns
   one reference to each, so an instance with N failing calls has each released N + 1
   times, N more than the layer took. Every call type that raises goes that one way (one
   release of each of the three per call, status fmi2Fatal): get* of an unknown or mistyped
   value reference, set* of an output, of a mistyped reference or of a value outside the
   DBC's range, a doStep that raises (an input never set, a step other than 10 ms), an
   exitInitializationMode that raises (a bad parameter); setupExperiment,
   enterInitializationMode, terminate and get/setFMUstate do not raise here but would go
   the same way. A refused step (``do_step`` returns False: fmi2Discard) raises nothing and
   releases nothing; an ``__init__`` that raises (no FMI entry) makes the layer release its
   class reference only, which it owns: balanced as it is.
   Balance: ``fmi_entry`` gives the layer, on each call that raises through it, one strong
   reference to each of the three that no Python object holds (``Py_IncRef``): N given + 1
   owned = N + 1 released, and after ``fmi2FreeInstance`` each object's count is its
   holders', so an instance that failed is freed like one that never did. An instance whose
   queue the layer never asked for (made in Python, not by the layer) is given nothing.
   Before, the reference was kept by appending the three to a module list: the count was
   right while the list lived, but a list is itself a holder, which the garbage collector
   counts and which releases its entries when it goes (at interpreter exit), so each object
   ended with N references fewer than its holders. A refused set (N = 1) freed the queue at
   exit under the instance still holding it, and the collector's traversal crashed on it
   (SIGSEGV under ``PYTHONMALLOC=debug``, in the test process and in a host process after
   three refused calls; the normal allocator hid the use after free).
   ``GuardedSlave`` routes every method the layer calls on an instance through
   ``fmi_entry`` and checks value references before pythonfmu's tables are read.
3. On each instantiation (``findClass``) the layer imports the slave script's module (the
   first time, that runs the script) and then runs the script again in the module's
   namespace with locals of its own (``PyEval_EvalCode(code, module dict, new dict)``),
   after which it releases one reference to that namespace which ``PyModule_GetDict`` only
   lent it (``Py_DECREF(pGlobals)``). K instantiations: the script runs K + 1 times, K
   references released. The script calls ``pin_namespace`` on each run; the layer's runs
   (globals and locals differ) give one reference no Python object holds, the import's run
   none: K given, K released. (A list of the namespace, as before, freed it under its
   module once the list went: the same mistake as in 2.)

A reference given to the layer is taken with the interpreter's own ``Py_IncRef`` (ctypes):
the layer releases it with ``Py_DECREF``, so nothing on the Python side releases it again.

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

from vecu.tools.fmu import require_pythonfmu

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

# the interpreter's Py_IncRef, a foreign function of our own (not ctypes.pythonapi's, whose
# argtypes other code may set): a strong reference that no Python object holds
_py_incref = ctypes.PYFUNCTYPE(None, ctypes.py_object)(("Py_IncRef", ctypes.pythonapi))
_LIBS: dict[str, Any] = {}  # library path -> its finalizePythonInterpreter


class FmuError(Exception):
    """A user's mistake: its text is the one sentence pythonfmu logs (it logs the repr)."""

    def __repr__(self) -> str:
        return str(self)


def give_layer_reference(obj: object) -> None:
    """One strong reference to ``obj`` that no Python object holds: the one the layer releases
    although it never took it (faults 2 and 3)."""
    _py_incref(obj)


def pin_namespace(namespace: dict[str, Any]) -> None:
    """The slave script's namespace, on each run of the script; the script calls this.

    pythonfmu 0.7's FMI layer, on each instantiation, runs the script once more in the
    module's namespace with locals of its own and then releases one reference to that
    namespace that it never took (fault 3): that run gives it one, the import's run (globals
    and locals the same dict, no release after it) none. Without it the namespace is freed
    under the module (the second instance finds ``module has no attribute 'VecuEcu'``, the
    process may crash).
    """
    caller = sys._getframe(1)  # the script's module-level frame
    if caller.f_globals is namespace and caller.f_locals is not namespace:
        give_layer_reference(namespace)


def keep_on_failure(slave: GuardedSlave) -> None:
    """A slave's FMI call is about to raise into the layer, which then releases its instance,
    log queue and class references once more each (fault 2): one each for it to release.

    An instance whose queue the layer never asked for (``_get_log_queue``, its first call
    after constructing one) is not the layer's: nothing will be released, nothing is given.
    """
    queue = slave._layer_queue
    if queue is None:
        return
    for obj in (slave, queue, type(slave)):
        give_layer_reference(obj)


def fmi_entry(method: F) -> F:
    """A method the FMI layer calls: on any exception, ``keep_on_failure`` once per call, and
    the slave's ``after_fatal`` (the exception is fmi2Fatal to the host)."""

    @functools.wraps(method)
    def call(self: Any, *args: Any) -> Any:
        if self._in_fmi_call:  # called from another entry: the outer one keeps
            return method(self, *args)
        self._in_fmi_call = True
        try:
            return method(self, *args)
        except BaseException:
            keep_on_failure(self)
            self.after_fatal()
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
    """``Fmi2Slave`` whose every FMI entry gives the layer the references it releases when the
    entry raises (fault 2) and refuses an unknown or mistyped value reference with one
    sentence."""

    _in_fmi_call = False
    _layer_queue: list[Any] | None = None  # the log queue the layer holds (pMessages_)

    def _get_log_queue(self) -> list[Any]:
        # the layer's first call on an instance it constructed (also after fmi2Reset): what
        # this returns is the pMessages_ it releases on a failing call
        queue = super()._get_log_queue()
        self._layer_queue = queue
        return queue

    def after_fatal(self) -> None:
        """An FMI call is about to fail with fmi2Fatal: after it the host may only free the
        instance (FMI 2.0), never terminate it; a slave releases here what terminate would."""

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
