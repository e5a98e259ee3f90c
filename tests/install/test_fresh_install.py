"""A fresh machine: the README's two commands in a new venv, in both orders (slow, needs PyPI).

Each scenario copies the repository to tmp and makes a venv WITHOUT system site packages,
so every dependency comes from the package index through pip's ordinary resolution, with
build isolation, as a user's machine gets it (pip's default cache makes a rerun faster).
Checks run from another directory, so nothing is imported from the copy by accident.

Pass criteria, after ``pip install . && vecu run`` (the README's first line, run as is):
  * ``vecu --help`` and every ``vecu NAME --help`` exit 0;
  * every module of the installed ecu, plant, tools, common and dbc packages imports (an
    undeclared run-time dependency fails here: it is not in the venv), but the FMU slave,
    whose base class is pythonfmu's: it says in one sentence which extra it needs;
  * a short ``vecu run`` writes its summary; the DBC files and the benchmark's C source are
    found in site-packages; python-can's udp_multicast packing works (msgpack);
  * a kernel run from the installed copy caches under VECU_CACHE_DIR, and no .nbi/.nbc file
    exists anywhere in site-packages; ``vecu tirefit`` without scipy is one sentence, exit 2;
then ``pip install -e ".[test]" && python3 -m pytest -q`` (the second line, on a few test
files): ``vecu`` works and imports the editable copy, nothing of the packages is left in
site-packages to shadow it, no cache file beside the sources.
In the reverse order (a fresh venv): after the editable install and then ``pip install .``,
``vecu`` runs from site-packages and no cache file is in either place.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

from vecu.tools.cli.commands import COMMANDS

sys.path.insert(0, os.path.dirname(__file__))
from readme_cmds import readme_lines

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("vecu",)  # the one installed package: vecu.common, vecu.dbc, ... inside
README_LINES = ["pip install . && vecu run", 'pip install -e ".[test]" && python3 -m pytest -q']
# what the second README line's pytest runs here (the whole suite would test itself)
SUITE_SAMPLE = (
    "-p no:cacheprovider tests/install/test_declared_imports.py tests/tools/test_tirefit.py"
)
COPY_IGNORE = shutil.ignore_patterns(
    ".git", "__pycache__", "*.egg-info", "build", "dist", ".venv", "venv*", "runs",
    ".pytest_cache", ".ruff_cache", "*.nbi", "*.nbc",
)  # fmt: skip

IMPORT_ALL = """\
import importlib, pkgutil, sys
names = []
for top in {packages!r}:
    pkg = importlib.import_module(top)
    names.append(top)
    names += [m.name for m in pkgutil.walk_packages(pkg.__path__, top + ".")]
failed, extra_only = [], []
for name in names:
    try:
        mod = importlib.import_module(name)
    except Exception as exc:
        # a module that cannot exist without its extra (the FMU slave's base class) says so
        # in one sentence naming it
        if 'pip install "vecu[' in str(exc):
            extra_only.append(name)
        else:
            failed.append(f"{{name}}: {{exc!r}}")
        continue
    assert "site-packages" in (mod.__file__ or ""), (name, mod.__file__)
print(len(names), "modules")
assert not failed, failed
assert extra_only == [
    "vecu.tools.fmu.hostsafety", "vecu.tools.fmu.slave", "vecu.tools.fmu.variables"
], extra_only
"""

INSTALLED_FILES = """\
from vecu import dbc
from can.interfaces.udp_multicast.utils import pack_message, unpack_message
import can
from vecu.tools.bench import allocs
for name in (dbc.INPUTS, dbc.OUTPUTS, dbc.TRUTH):
    p = dbc.path(name)
    assert "site-packages" in str(p) and p.is_file(), p
assert "site-packages" in str(allocs._SRC) and allocs._SRC.is_file(), allocs._SRC
msg = can.Message(arbitration_id=0x123, data=b"12345678", is_extended_id=False)
assert unpack_message(pack_message(msg)).data == msg.data
print("compiler", allocs.available())
"""

KERNEL = """\
from vecu.ecu.com.crc import crc8
assert crc8(b"123456789") == 0x4B  # SPEC 2: CRC-8 SAE J1850 check value
import vecu.common.jit  # noqa: F401  (loads common.jit for the name common)
from vecu import common, ecu
print(ecu.__file__)
print(common.jit.numba_cache_dir())
"""


class Machine:
    """A repository copy and a fresh venv without system site packages, like a user's."""

    def __init__(self, tmp: Path) -> None:
        self.src = tmp / "src"
        shutil.copytree(ROOT, self.src, ignore=COPY_IGNORE)
        self.venv = tmp / "venv"
        venv.EnvBuilder(with_pip=True, system_site_packages=False).create(self.venv)
        self.bin = self.venv / "bin"
        self.elsewhere = tmp / "elsewhere"
        self.elsewhere.mkdir()
        self.tmp = tmp
        drop = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "VECU_CACHE_DIR")
        env = {k: v for k, v in os.environ.items() if k not in drop}
        env = {k: v for k, v in env.items() if not k.startswith(("NUMBA_", "PYTEST_"))}
        env.update(PATH=f"{self.bin}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(self.venv))
        env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
        self.env = env
        (self.site,) = (self.venv / "lib").glob("python3*/site-packages")

    def sh(self, command: str, cwd: Path | None = None, timeout: float = 900, **env: str) -> str:
        """Run ``command`` in bash (as typed in a shell); its stdout, or fail with its output."""
        res = subprocess.run(
            ["bash", "-c", command],
            cwd=cwd or self.elsewhere,
            env={**self.env, **env},
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if res.returncode != 0:
            pytest.fail(
                f"`{command}` exited {res.returncode}\n--- stdout\n{res.stdout[-3000:]}"
                f"\n--- stderr\n{res.stderr[-3000:]}"
            )
        return res.stdout

    def python(self, code: str, **env: str) -> str:
        return self.sh(f"python -c {_quote(code)}", **env)

    def short_run(self, name: str) -> None:
        out = self.tmp / name
        self.sh(f"vecu run --duration 0.3 --no-report --no-progress --out {out}")
        assert (out / "summary.json").is_file()

    def cache_files(self) -> list[Path]:
        return [p for d in (self.site, self.src) for p in d.rglob("*.nb[ic]")]

    def project_dirs_in_site(self) -> list[str]:
        return sorted(p.name for p in self.site.iterdir() if p.name in PACKAGES)


def _quote(code: str) -> str:
    return "'" + code.replace("'", "'\"'\"'") + "'"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Machine:
    """``pip install . && vecu run`` in the repository copy of a fresh venv."""
    assert readme_lines() == README_LINES, "the README's two commands changed: update this test"
    m = Machine(tmp_path_factory.mktemp("readme-order"))
    m.sh(README_LINES[0], cwd=m.src)
    assert list((m.src / "runs").glob("*/summary.json")), "vecu run wrote no summary"
    return m


@pytest.mark.slow
def test_every_command_answers_help(installed):
    out = installed.sh("vecu --help")
    assert all(name in out for name in COMMANDS)
    for name in COMMANDS:
        assert f"usage: vecu {name}" in installed.sh(f"vecu {name} --help")


@pytest.mark.slow
def test_every_installed_module_imports(installed):
    assert "modules" in installed.python(IMPORT_ALL.format(packages=PACKAGES))


@pytest.mark.slow
def test_short_run_and_the_shipped_files(installed):
    installed.short_run("short-run")
    out = installed.python(INSTALLED_FILES)
    if shutil.which("gcc") or shutil.which("cc"):
        assert "compiler True" in out  # the bench's allocator counter builds from site-packages


@pytest.mark.slow
def test_kernels_cache_outside_site_packages(installed):
    cache = installed.tmp / "kernel-cache"
    out = installed.python(KERNEL, VECU_CACHE_DIR=str(cache)).splitlines()
    assert str(installed.site) in out[0]
    assert Path(out[1]).is_relative_to(cache) and list(cache.rglob("*.nbi"))
    assert installed.cache_files() == []  # not in site-packages (nor in the copy)


@pytest.mark.slow
def test_tirefit_without_scipy_names_the_extra(installed):
    res = subprocess.run(
        [installed.bin / "vecu", "tirefit", "--commonroad-vehicle", "2"],
        cwd=installed.elsewhere,
        env=installed.env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and 'pip install "vecu[fit]"' in res.stderr


@pytest.mark.slow
def test_then_the_editable_install_works(installed):
    m = installed
    m.sh(f"{README_LINES[1]} {SUITE_SAMPLE}", cwd=m.src)
    assert m.project_dirs_in_site() == []  # nothing left to shadow the editable copy
    assert m.python(
        "import vecu.plant.models.base; from vecu import ecu, plant; print(ecu.__file__)"
    ).startswith(str(m.src))
    m.sh("vecu --help")
    m.short_run("editable-run")
    assert m.cache_files() == []


@pytest.mark.slow
def test_reverse_order_editable_then_installed(tmp_path):
    m = Machine(tmp_path)
    m.sh(f"{README_LINES[1]} {SUITE_SAMPLE}", cwd=m.src)
    m.sh(README_LINES[0], cwd=m.src)
    assert m.python(
        "import vecu.plant.models.base; from vecu import ecu, plant; print(ecu.__file__)"
    ).startswith(str(m.site))
    assert m.project_dirs_in_site() == list(PACKAGES)
    m.sh("vecu --help")
    assert m.cache_files() == []
