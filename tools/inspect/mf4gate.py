"""python-can without asammdf until an MF4 file needs it.

``import can`` imports every log reader and writer of ``can.io``, and ``can.io.mf4`` imports
asammdf (with pandas, sympy and more: about 1 s) whenever it is installed, although only an
``.mf4`` file needs it. ``defer_asammdf()`` makes that import fail for a while (an entry
``None`` in ``sys.modules``, which python-can's ``mf4`` module catches as "asammdf not
installed"), so a ``vecu`` process that imports python-can later loads no asammdf;
``mf4_ready()``, called before an MF4 file is read or written (``tools.inspect.logio``),
lifts the block and re-executes ``can.io.mf4`` with asammdf (in place: the classes python-can
already handed out see the module's new globals).

The block is taken only when neither python-can nor asammdf is loaded yet (a process that
imported python-can first keeps it as it is), and ``defer_asammdf`` returns the function that
lifts it: the CLI lifts it when the command returns.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable

BLOCKED = "asammdf"
MF4_MODULE = "can.io.mf4"


def lift() -> None:
    """Lift the block (asammdf imports again; python-can's MF4 module stays as it was)."""
    if BLOCKED in sys.modules and sys.modules[BLOCKED] is None:
        del sys.modules[BLOCKED]


def defer_asammdf() -> Callable[[], None]:
    """Block asammdf's import until ``mf4_ready()`` (or the returned function) lifts it; a
    no-op when python-can or asammdf is loaded already."""
    if "can" in sys.modules or BLOCKED in sys.modules:
        return lambda: None
    sys.modules[BLOCKED] = None  # type: ignore[assignment]
    return lift


def deferred() -> bool:
    """Whether python-can's MF4 module was loaded without asammdf (or is blocked from it)."""
    if sys.modules.get(BLOCKED, False) is None:
        return True
    mod = sys.modules.get(MF4_MODULE)
    return mod is not None and getattr(mod, "asammdf", None) is None


def mf4_ready() -> None:
    """Lift the block and give python-can's MF4 reader and writer asammdf (when installed)."""
    lift()
    mod = sys.modules.get(MF4_MODULE)
    if mod is None or getattr(mod, "asammdf", None) is not None:
        return
    if importlib.util.find_spec(BLOCKED) is not None:
        importlib.reload(mod)
