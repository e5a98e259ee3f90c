"""``vecu warmup``: on an empty cache it compiles and the index files appear; a second call
says the cache is warm and writes nothing; ``--check`` tells warm from cold, a cache with a
kernel removed included.

Each call runs in a fresh interpreter with its own ``VECU_CACHE_DIR`` (this one's kernels are
bound to the suite's cache). A full warmup compiles for minutes: the calls name one part
(``--only``, the same code path), the decoder, the smallest.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from vecu.tools.cli import progress
from vecu.tools.cli.commands import warmup

ROOT = Path(__file__).resolve().parents[2]
PART = "decoder"


def _warmup(cache: Path, *args: str, only: str | None = PART) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    env["VECU_CACHE_DIR"] = str(cache)
    argv = [
        sys.executable,
        "-m",
        "vecu.tools.cli",
        "warmup",
        *(["--only", only] if only else []),
        *args,
    ]
    return subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)


def _index_files(cache: Path) -> dict[str, int]:
    return {p.relative_to(cache).as_posix(): p.stat().st_mtime_ns for p in cache.rglob("*.nbi")}


def test_an_empty_cache_is_filled_then_said_warm(tmp_path):
    cache = tmp_path / "cache"
    cold = _warmup(cache)
    assert cold.returncode == 0, cold.stderr
    files = _index_files(cache)
    assert any(f.endswith(".nbi") and "/ecu/com/kernels.decode_frame-" in f for f in files)
    assert "compiling the numerical kernels" in cold.stderr  # the notice, then the watch
    assert "kernels compiled in" in cold.stdout and "done in" in cold.stdout
    assert "Traceback" not in cold.stderr

    again = _warmup(cache)
    assert again.returncode == 0, again.stderr
    assert "kernels warm" in again.stdout and "compiling" not in again.stderr
    assert _index_files(cache) == files  # nothing compiled, no index rewritten
    assert _warmup(cache, "--check").returncode == 0
    others = _warmup(cache, "--check", only=None)  # every part: the others are not cached
    assert others.returncode == 1 and "not warm" in others.stdout, others.stderr

    # a kernel gone from the cache (a partial clean): not warm any more
    victim = next(cache.rglob("kernels.decode_frame-*.nbi"))
    victim.unlink()
    check = _warmup(cache, "--check")
    assert check.returncode == 1 and "not warm" in check.stdout


def test_check_on_an_empty_cache_compiles_nothing(tmp_path):
    cache = tmp_path / "empty"
    res = _warmup(cache, "--check")
    assert res.returncode == 1 and "not warm" in res.stdout
    assert not cache.exists() or _index_files(cache) == {}


def test_every_commands_kernels_have_a_part():
    """Each kernel list the commands' compile notices look at (``tools.cli.progress.KERNELS_*``,
    the plant models' own) is an entry of some warmup part that is run."""
    lists = {k: v for k, v in vars(progress).items() if k.startswith("KERNELS_")}
    lists |= {f"plant {m}": progress.plant_kernels(m) for m in ("mb", "twotrack")}
    covered = {k for part in warmup.PARTS for k in warmup.ENTRIES[part]}
    assert set(warmup.PARTS) == set(warmup.ENTRIES) == set(warmup._WORK)
    missing = {name: sorted(set(v) - covered) for name, v in lists.items() if set(v) - covered}
    assert missing == {}


PROBE = """
import json, sys
from numba.core.dispatcher import Dispatcher
from vecu.tools.cli import main
from vecu.tools.cli.commands import warmup

def compiled():
    # every kernel of the project's modules imported so far: its signatures (compiled or
    # loaded in this process)
    return {f"{m}.{n}": sorted(map(str, d.signatures))
            for m, mod in list(sys.modules.items()) if m.split(".")[0] in PKGS
            for n, d in list(vars(mod).items()) if isinstance(d, Dispatcher)}

PKGS = ("common", "ecu", "plant", "tools")
warmup._WORK["replay"]()  # the part's work alone: the suite's cache keeps no marker of it
before = compiled()
for argv in json.loads(sys.argv[1]):
    assert main(argv) == 0, argv
after = compiled()
print("NEW " + json.dumps({k: v for k, v in after.items() if v != before.get(k, [])}))
"""


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"), reason="no kernels")
def test_the_replay_part_runs_every_kernel_a_replay_runs(tmp_path):
    """After the replay part's work, replays of our own log (blocks, and frame by frame with
    --with-inputs) and of another car's (both phases) compile or load no kernel and no
    signature more in that process: whatever a replay runs, ``vecu warmup`` cached."""
    from vecu.tools.rig.embedded import EmbeddedRun

    own = tmp_path / "traffic.log"
    EmbeddedRun("sine_with_dwell", model="twotrack", seed=1, log_path=own, duration=1.0).run()
    fix = ROOT / "tests" / "data" / "replay"
    car = [str(fix / "fixcar.log"), "--dbc", str(fix / "fixcar.dbc"),
           "--mapping", str(fix / "fixcar.toml")]  # fmt: skip
    cases = [[str(own)], [str(own), "--with-inputs"], car, [*car, "--cycles-from-first-frame"]]
    argvs = [["replay", *c, "--out", str(tmp_path / f"out{i}")] for i, c in enumerate(cases)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argvs)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=1800)  # fmt: skip
    line = [x for x in run.stdout.splitlines() if x.startswith("NEW ")]
    assert line, run.stderr[-3000:]
    assert json.loads(line[0][4:]) == {}
    assert set(progress.KERNELS_REPLAY) <= set(warmup.ENTRIES["replay"])
