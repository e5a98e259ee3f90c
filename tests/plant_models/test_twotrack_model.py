"""The plant's two-track model on its own: equations, per-wheel parameters, range, kernels."""

from __future__ import annotations

import gc
import math
import os
import subprocess
import sys
import textwrap
import tomllib
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from numba.core.runtime import _nrt_python, rtsys

from vecu.plant import truth as TR
from vecu.plant.models import twotrack_eqs as E
from vecu.plant.models.base import Command, ModelRangeError
from vecu.plant.models.twotrack import TwoTrackModel
from vecu.plant.models.twotrack_params import (
    PARAMS_DIR,
    load_twotrack_params,
    twotrack_params_from_dict,
)

ROOT = Path(__file__).resolve().parents[2]
G = 9.81


def _doc(vehicle: int = 2) -> dict:
    return tomllib.loads((PARAMS_DIR / f"vehicle{vehicle}.toml").read_text(encoding="utf-8"))


def test_friction_per_slip_has_its_small_slip_limit_and_guards():
    c1, c2, c3 = 1.2493, 24.828, 0.49011
    f = E.friction_per_slip
    limit = c1 * c2 - c3  # d mu / d s at 0 (erratum 3)
    assert f(0.0, c1, c2, c3, 1.0) == limit
    assert f(1e-7, c1, c2, c3, 1.0) == pytest.approx(limit, rel=1e-5)  # continuous at 0
    s = 0.08
    assert f(s, c1, c2, c3, 1.0) * s == pytest.approx(c1 * (1 - math.exp(-c2 * s)) - c3 * s)
    # Beyond the cap mu is held at mu(cap), so mu/s falls as 1/s; mu is never negative.
    assert f(4.0, c1, c2, c3, 1.0) * 4.0 == pytest.approx(f(1.0, c1, c2, c3, 1.0))
    assert f(5.0, 0.1, 1.0, 2.0, 10.0) == 0.0


def test_loads_follow_eq_16_with_the_half_track():
    tt = load_twotrack_params(2)
    _, wh = tt.arrays(0.0)
    fz = np.zeros(4)
    ax, ay = -4.0, 3.0  # braking in a left turn
    E.wheel_loads(ax, ay, wh, fz)
    m, h, lf, lr = tt.mass, tt.cg_height, tt.lf, tt.lr
    wb = lf + lr
    front = lr * m * G / (2 * wb) - m * h * ax / (2 * wb)
    rear = lf * m * G / (2 * wb) + m * h * ax / (2 * wb)
    lat_f = (lr / wb) * m * h * ay / (2 * tt.half_track_front)  # erratum 4: 2 E, E the half-track
    lat_r = (lf / wb) * m * h * ay / (2 * tt.half_track_rear)
    expect = [front - lat_f, front + lat_f, rear - lat_r, rear + lat_r]  # left unloads
    assert fz == pytest.approx(expect, rel=1e-12)
    assert fz.sum() == pytest.approx(m * G, rel=1e-12)
    E.wheel_loads(0.0, 40.0, wh, fz)  # a lifted wheel carries nothing
    assert fz[0] == 0.0 and fz[2] == 0.0


def test_every_wheel_has_its_own_parameters():
    doc = _doc()
    doc["twotrack"]["wheel_inertia"] = [1.7, 1.7, 3.4, 1.7]  # a heavy rear-left wheel
    doc["twotrack"]["c1"] = [1.2, 1.1]  # [front, rear]
    tt = twotrack_params_from_dict(doc)
    assert tt.c1 == (1.2, 1.2, 1.1, 1.1) and tt.loaded_radius == tt.rolling_radius
    model = TwoTrackModel(params=tt)
    model.reset(20.0)
    cmd = Command()
    cmd.drive[2:] = 300.0  # the same drive torque on both rear wheels
    w0 = model.truth[TR.OMEGA : TR.OMEGA + 4].copy()
    model.step(1e-3, cmd)
    dw = model.truth[TR.OMEGA : TR.OMEGA + 4] - w0
    assert abs(dw[0]) < 1e-6 and abs(dw[1]) < 1e-6 and dw[3] > 0.0  # undriven fronts
    assert dw[2] / dw[3] == pytest.approx(0.5, rel=0.02)  # twice the inertia, half the spin-up


def test_a_runaway_wheel_is_a_one_sentence_range_error():
    model = TwoTrackModel()
    model.reset(20.0)
    cmd = Command()
    cmd.drive[3] = 4.0e4  # no tire can hold this: the wheel spins up past the envelope
    with pytest.raises(ModelRangeError, match="two-track model cannot continue") as exc:
        for _ in range(2000):
            model.step(1e-3, cmd)
    assert "\n" not in str(exc.value)


def test_straight_free_rolling_stays_straight_and_keeps_its_speed():
    model = TwoTrackModel()
    model.reset(25.0, yaw0=0.3)
    cmd = Command()
    for _ in range(500):
        model.step(1e-3, cmd)
    tr = model.truth
    assert tr[TR.VX] == pytest.approx(25.0, abs=1e-9) and tr[TR.VY] == 0.0 and tr[TR.YAW] == 0.3
    assert tr[TR.POS_X] == pytest.approx(0.5 * 25.0 * math.cos(0.3), rel=1e-12)
    assert tr[TR.POS_Y] == pytest.approx(0.5 * 25.0 * math.sin(0.3), rel=1e-12)


@pytest.mark.parametrize("vehicle", [1, 2, 3])
def test_every_commonroad_vehicle_has_two_track_values(vehicle):
    model = TwoTrackModel(vehicle, 0.01)
    model.reset(20.0)
    cmd = Command()
    cmd.delta[:2] = 0.02
    for _ in range(1000):
        model.step(1e-3, cmd)
    assert model.truth[TR.YAW_RATE] > 0.1 and np.isfinite(model.truth).all()
    fz = model.truth[TR.FZ : TR.FZ + 4].sum()
    assert fz == pytest.approx(model.mass * G, rel=1e-12)


def _nrt() -> tuple[int, int]:
    """(allocator calls so far, allocations still alive) of numba's runtime."""
    _nrt_python.memsys_enable_stats()
    st = rtsys.get_allocation_stats()
    return st.alloc + st.mi_alloc, (st.alloc - st.free) + (st.mi_alloc - st.mi_free)


def test_the_plant_step_does_not_allocate():
    model = TwoTrackModel(2, 0.01)
    model.reset(20.0)
    cmd = Command()
    cmd.delta[:2] = 0.02
    cmd.brake[:] = 200.0
    model.step(1e-3, cmd)  # compile / load the cache
    gc.collect()
    gc.disable()
    try:
        tracemalloc.start()
        model.step(1e-3, cmd)
        nrt0 = _nrt()
        traced0, _ = tracemalloc.get_traced_memory()
        for _ in range(20_000):
            model.step(1e-3, cmd)
        traced1, _ = tracemalloc.get_traced_memory()
        nrt1 = _nrt()
        tracemalloc.stop()
    finally:
        gc.enable()
    # Only the call boundary touches numba's allocator: it wraps each of the step kernel's 9
    # array arguments (2 calls each); nothing inside the step allocates.
    assert nrt1[1] == nrt0[1], "numba memory left allocated"
    assert (nrt1[0] - nrt0[0]) / 20_000 <= 2 * 9
    assert traced1 - traced0 <= 2048


SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    from vecu.plant.models.base import Command
    from vecu.plant.models.twotrack import TwoTrackModel
    m = TwoTrackModel(2, 0.01)
    m.reset(19.4)
    cmd = Command()
    rows = []
    for i in range(300):
        cmd.delta[:2] = 0.03 * min(i / 100, 1.0)
        cmd.brake[:] = 300.0 if i > 150 else 0.0
        m.step(1e-3, cmd)
        rows.append(m.truth.copy())
    np.save(sys.argv[1], np.array(rows))
    """
)


def test_compiled_and_pure_python_agree(tmp_path):
    out = {}
    for jit in (True, False):
        env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
        path = tmp_path / f"jit{int(jit)}.npy"
        subprocess.run(
            [sys.executable, "-c", SCRIPT, str(path)], check=True, cwd=ROOT, env=env, timeout=300
        )
        out[jit] = np.load(path)
    scale = np.maximum(np.abs(out[False]).max(axis=0), 1e-3)
    assert (np.abs(out[True] - out[False]).max(axis=0) / scale).max() < 1e-9
