"""numba's on-disk cache (``common.jit``): outside the source tree, never stale, optional.

Each case runs in a subprocess on a copy of ``common/`` in tmp (its own ``VECU_CACHE_DIR``),
with two synthetic kernel modules added to the copy: ``common/probe_callee.py`` holds a
kernel and the constant it compares with, ``common/probe_caller.py`` a kernel that calls it.

Pass criteria:
  * the second run loads the caller from the cache (a hit), and prints the same verdict;
  * after the callee's constant is edited (the caller's file unchanged), the next run prints
    the new verdict (numba's own cache served the old one: it stamps only the caller's file);
  * nothing is written inside the copied source tree, everything under VECU_CACHE_DIR;
  * with a cache directory that cannot be created, the kernels run uncached and stderr has
    exactly one warning about it (no ``RuntimeError: cannot cache function``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

CALLEE = """\
from vecu.common.jit import kernel

LIMIT = {limit}


@kernel
def verdict(d):
    return 1 if d <= LIMIT else 0


@kernel
def spare(d):
    return d + 1
"""

CALLER = """\
from vecu.common.jit import kernel
from vecu.common.probe_callee import verdict


@kernel
def check(d):
    return verdict(d) * 10
"""

PROBE = """\
from vecu import common
from vecu.common import probe_caller as c
assert common.__file__.startswith({src!r}), common.__file__
print("verdict", c.check(4))
print("hits", sum(c.check.stats.cache_hits.values()))
"""


def _tree(tmp_path: Path, limit: int) -> Path:
    src = tmp_path / "src"
    shutil.copytree(ROOT / "vecu", src / "vecu", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "common", src / "common", ignore=shutil.ignore_patterns("__pycache__"))
    (src / "common" / "probe_callee.py").write_text(CALLEE.format(limit=limit))
    (src / "common" / "probe_caller.py").write_text(CALLER)
    return src


def _run(src: Path, cache: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "PYTHON"))}
    env.update(VECU_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run(
        [sys.executable, "-c", PROBE.format(src=str(src))],
        cwd=src,  # the copy comes first on sys.path
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _out(res: subprocess.CompletedProcess[str]) -> dict[str, int]:
    assert res.returncode == 0, res.stderr
    return {k: int(v) for k, v in (line.split() for line in res.stdout.splitlines())}


def _cache_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_callee_edit_in_another_file_is_never_served_stale(tmp_path):
    src, cache = _tree(tmp_path, limit=3), tmp_path / "cache"
    assert _out(_run(src, cache)) == {"verdict": 0, "hits": 0}  # 4 > 3, compiled
    assert _out(_run(src, cache)) == {"verdict": 0, "hits": 1}  # loaded from the cache
    (src / "common" / "probe_callee.py").write_text(CALLEE.format(limit=5))
    assert _out(_run(src, cache))["verdict"] == 10  # 4 <= 5: the new callee
    assert _out(_run(src, cache)) == {"verdict": 10, "hits": 1}
    assert _cache_files(src) == []  # nothing beside the sources
    files = _cache_files(cache)
    assert files and all(f.is_relative_to(cache / "numba") for f in files)
    # one key folder per source state, the module's package path inside it
    keys = {f.relative_to(cache / "numba").parts[0] for f in files}
    assert len(keys) == 2
    assert {f.relative_to(cache / "numba").parts[1] for f in files} == {"common"}


def _unwritable_cache(tmp_path: Path) -> Path:
    """A cache path that cannot be created, for root too: it runs through a regular file."""
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    return blocker / "cache"


@pytest.mark.parametrize("where", ["below-a-file", "read-only-folder"])
def test_unwritable_cache_runs_uncached_with_one_warning(tmp_path, where):
    src = _tree(tmp_path, limit=3)
    if where == "below-a-file":
        cache = _unwritable_cache(tmp_path)
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into a read-only folder; the file-path case covers it")
        cache = tmp_path / "ro"
        cache.mkdir()
        cache.chmod(0o500)
    res = _run(src, cache)
    assert _out(res) == {"verdict": 0, "hits": 0}
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, res.stderr
    assert "cannot write the numba cache" in lines[0] and "VECU_CACHE_DIR" in lines[0]
    assert "RuntimeError" not in res.stderr
    assert _cache_files(src) == []


def test_cache_root_follows_the_environment(monkeypatch, tmp_path):
    from vecu.common import jit

    monkeypatch.delenv("VECU_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_root() == tmp_path / "xdg" / "vecu"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # the XDG spec: ignore it
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert jit.cache_root() == tmp_path / "home" / ".cache" / "vecu"
    monkeypatch.setenv("VECU_CACHE_DIR", str(tmp_path / "mine"))
    assert jit.cache_root() == tmp_path / "mine"
    assert jit.numba_cache_dir() == tmp_path / "mine" / "numba" / jit.source_key()


def test_old_key_folders_are_pruned_when_a_new_one_is_made(tmp_path):
    from vecu.common.jit import KEEP_KEYS, KEY_LENGTH

    src, cache = _tree(tmp_path, limit=3), tmp_path / "cache"
    numba_dir = cache / "numba"
    old = [numba_dir / (f"{i:x}" * KEY_LENGTH)[:KEY_LENGTH] for i in range(KEEP_KEYS + 2)]
    for age, folder in enumerate(old):  # old[0] the most recently used
        folder.mkdir(parents=True)
        os.utime(folder, (1e9 - age * 1000, 1e9 - age * 1000))
    (numba_dir / "not-a-key").mkdir()
    _out(_run(src, cache))
    left = {p.name for p in numba_dir.iterdir()}
    new = left - {p.name for p in old} - {"not-a-key"}
    assert len(new) == 1  # this tree's key
    assert left == new | {"not-a-key"} | {p.name for p in old[: KEEP_KEYS - 1]}
