"""The compile notice on a cold numba cache (``tools.cli.progress.compile_notice``,
``tools.cli.compilewatch``): alive lines while it lasts, its end seen by the cache, the measured
duration told the next time. No timing is asserted: waits are bounded polls."""

from __future__ import annotations

import io
import json
import time

from vecu.common.jit import cache_root, numba_cache_dir
from vecu.tools.cli import compilewatch, progress

KERNELS = ("ecu/runtime/cycle.ecu_cycle",)


def _wait_for(out: io.StringIO, text: str, limit_s: float = 20.0) -> bool:
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if text in out.getvalue():
            return True
        time.sleep(0.05)
    return False


def test_a_cold_compile_is_watched_to_its_end_and_timed(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    monkeypatch.setenv("VECU_CACHE_DIR", str(tmp_path))
    out = io.StringIO()
    assert progress.compile_notice("vecu t", KERNELS, out, every_s=0.6)
    watch = progress.last_watch
    try:
        first = out.getvalue().splitlines()[0]
        assert "compiling the numerical kernels" in first and compilewatch.FIRST_TIME in first
        assert _wait_for(out, "vecu t: still compiling ("), "no alive line while compiling"
        index = numba_cache_dir() / "ecu" / "runtime" / "cycle.ecu_cycle-230.py311.nbi"
        index.parent.mkdir(parents=True)
        index.write_bytes(b"")  # what numba writes once the kernel is compiled
        assert _wait_for(out, "vecu t: compiled in "), "the compile's end was not seen"
        watch.join(5.0)
        times = json.loads((cache_root() / compilewatch.TIMES_FILE).read_text())
        assert times["vecu t"] == round(watch.seconds, 1) and watch.seconds > 0
    finally:
        watch.stop()
    index.unlink()  # an edit: cold again; the notice now tells the measured duration
    out2 = io.StringIO()
    assert progress.compile_notice("vecu t", KERNELS, out2, every_s=60.0)
    try:
        assert f"{watch.seconds:.0f} s the last time on this machine" in out2.getvalue()
    finally:
        progress.last_watch.stop()


def test_a_warm_cache_starts_no_watch(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    monkeypatch.setenv("VECU_CACHE_DIR", str(tmp_path))
    index = numba_cache_dir() / "ecu" / "runtime" / "cycle.ecu_cycle-230.py311.nbi"
    index.parent.mkdir(parents=True)
    index.write_bytes(b"")
    progress.last_watch = None
    out = io.StringIO()
    assert not progress.compile_notice("vecu t", KERNELS, out)
    assert out.getvalue() == "" and progress.last_watch is None


def test_a_broken_times_file_is_no_estimate(tmp_path, monkeypatch):
    monkeypatch.setenv("VECU_CACHE_DIR", str(tmp_path))
    (tmp_path / compilewatch.TIMES_FILE).write_text("not json")
    assert compilewatch.last_duration("vecu t") is None
    assert compilewatch.estimate_text("vecu t") == compilewatch.FIRST_TIME
