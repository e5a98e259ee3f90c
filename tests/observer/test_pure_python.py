"""The compiled kernels and the same source run as pure Python agree to 1e-9.

The pure-Python run is a subprocess with ``NUMBA_DISABLE_JIT=1`` (numba's own switch), so every
kernel, nested calls included, runs uncompiled. ``.py_func`` of the top-level kernel is checked
too (it calls the compiled inner kernels).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from vecu.ecu.observer import slots as S
from vecu.ecu.observer.uio import observer_step

ROOT = Path(__file__).resolve().parents[2]
N_STEPS = 400
START = 3500  # the steady turn, just before braking: all terms are active

SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    from vecu.ecu.observer import load_params, new_output, observer_step, open_loop_step
    from vecu.ecu.observer import slots as S
    d = np.load(sys.argv[1])
    p = load_params("cr_vehicle2").to_array()
    out = {}
    for integ in (0.0, 1.0):
        p[13] = integ  # P_INTEGRATOR
        for mode in (0, 1):
            x = d["x0"].copy(); y = new_output(); u = d["u"][0].copy()
            for i in range(d["u"].shape[0]):
                u[:] = d["u"][i]
                observer_step(x, u, p, 1e-3, mode, y)
            out[f"obs_{int(integ)}_{mode}"] = np.concatenate([x, y])
        x = d["x0"].copy(); y = new_output(); u = d["u"][0].copy()
        for i in range(d["u"].shape[0]):
            u[:] = d["u"][i]
            open_loop_step(x, d["tq"][i], u, p, 1e-3, y)
        out[f"open_{int(integ)}"] = np.concatenate([x, y])
    np.savez(sys.argv[2], **out)
    """
)


def _run(tmp_path: Path, bo: dict, jit: bool) -> dict:
    inp = tmp_path / "in.npz"
    x0 = np.zeros(S.N_X)
    x0[: S.N_STATE] = bo["x"][START - 1]
    x0[S.VX] += 0.5  # start a little off so the correction terms are exercised
    x0[S.T : S.T + 4] = 0.0
    sl = slice(START, START + N_STEPS)
    np.savez(inp, x0=x0, u=bo["u"][sl], tq=bo["torque"][sl])
    out = tmp_path / f"out_{int(jit)}.npz"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    if jit:
        env.pop("NUMBA_DISABLE_JIT", None)
    else:
        env["NUMBA_DISABLE_JIT"] = "1"
    subprocess.run(
        [sys.executable, "-c", SCRIPT, str(inp), str(out)],
        check=True,
        env=env,
        cwd=ROOT,
        timeout=120,
    )
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


def test_compiled_equals_pure_python(tmp_path, bo):
    compiled = _run(tmp_path, bo, jit=True)
    pure = _run(tmp_path, bo, jit=False)
    assert set(compiled) == set(pure) and len(compiled) == 6
    for key, a in compiled.items():
        b = pure[key]
        assert np.all(np.isfinite(a))
        # 1e-9 relative to the magnitude of each quantity (forces are ~1e3 N, angles ~1e-2).
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9, err_msg=key)


def test_py_func_of_the_step_equals_compiled(bo, p_cr2):
    xa = np.zeros(S.N_X)
    xa[: S.N_STATE] = bo["x"][START - 1]
    xb = xa.copy()
    ya, yb = np.zeros(S.N_Y), np.zeros(S.N_Y)
    for i in range(START, START + 50):
        ua, ub = bo["u"][i].copy(), bo["u"][i].copy()
        observer_step(xa, ua, p_cr2, 1e-3, 0, ya)
        observer_step.py_func(xb, ub, p_cr2, 1e-3, 0, yb)
    np.testing.assert_allclose(xa, xb, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ya, yb, rtol=1e-9, atol=1e-9)
