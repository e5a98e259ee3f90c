"""numba's first kernel load without two optional imports no replay kernel uses.

When a process loads its first kernel from the cache, numba initialises its target and
imports its registries; two of them import optional packages: ``numba.np.arraymath`` probes
for a BLAS by importing ``scipy.linalg.cython_blas`` (all of ``scipy.linalg``: f2py, pydoc,
the array API; about 0.2 s of a replay's start, measured) and ``numba.core.typing.cffi_utils``
imports ``cffi`` (with ``pycparser``: about 25 ms), although no kernel of ``ecu/`` or
``tools/replay/`` calls linear algebra or takes a cffi function. ``lean_first_load()``
blocks both (an entry ``None`` in ``sys.modules``: the ImportError numba catches) while the
replay's first kernels load, and lifts the block when it returns, so that a later
``import scipy`` or ``import cffi`` works as always. What stays, in this process only:
numba's notes that there is no BLAS (read by one helper, the inner product of
``np.correlate``/``np.convolve`` inside a kernel compiled later here: a loop instead of BLAS
``dot``) and no cffi (cffi functions cannot be passed to a kernel); no kernel of the project
uses either. A no-op for a package already imported, or when numba's registries are loaded.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

BLOCKED = ("scipy.linalg", "cffi")
REGISTRIES = "numba.np.arraymath"  # imported with the others at the first load


@contextlib.contextmanager
def lean_first_load() -> Iterator[None]:
    """Within: ``import scipy.linalg`` and ``import cffi`` fail unless imported before."""
    if REGISTRIES in sys.modules:
        yield
        return
    blocked = [name for name in BLOCKED if name not in sys.modules]
    for name in blocked:
        sys.modules[name] = None  # type: ignore[assignment]
    try:
        yield
    finally:
        for name in blocked:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]
