"""`pip install .` into a fresh venv; then `vecu --help` and the DBCs from another directory."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_fresh_venv_install(tmp_path):
    if not shutil.which("git") and not (ROOT / "pyproject.toml").exists():
        pytest.skip("no project tree to install from")
    env_dir = tmp_path / "venv"
    # system site packages: the dependencies are already installed there, so the test
    # needs no network; our package itself is built and installed into the venv.
    venv.EnvBuilder(with_pip=True, system_site_packages=True).create(env_dir)
    py = env_dir / "bin" / "python"
    src = tmp_path / "src"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".git", "__pycache__", "*.egg-info", "build", ".venv", "runs", ".pytest_cache"
        ),
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    subprocess.run(
        [py, "-m", "pip", "install", "--quiet", "--no-build-isolation", str(src)],
        check=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    vecu = env_dir / "bin" / "vecu"
    out = subprocess.run(
        [vecu, "--help"], capture_output=True, text=True, cwd=elsewhere, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "vecu run" in out.stdout
    probe = (
        "import dbc, ecu, pathlib; p = dbc.path(dbc.INPUTS); "
        "assert 'site-packages' in str(p), p; print(p)"
    )
    res = subprocess.run(
        [py, "-c", probe], capture_output=True, text=True, cwd=elsewhere, env=env, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert sys.prefix not in res.stdout or "venv" in res.stdout
