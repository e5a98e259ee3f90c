"""pip installs one package, ``vecu``, beside another distribution's ``tools`` and ``common``.

The repository keeps the customer's top-level folders (ecu/, plant/, tools/, common/, dbc/);
pyproject's ``package-dir`` maps them into ``vecu`` (issue 26: a generic ``tools`` or
``common`` in site-packages collides with any other distribution's).

Pass criteria:
  * pyproject names every package folder of the five (a subpackage it leaves out would be
    missing from the wheel, while the editable install still finds it), each mapped to its
    folder, and nothing else but ``vecu``;
  * (slow, needs PyPI) in a fresh venv without system site packages (the fresh-install test's
    ``Machine``), a dummy distribution with top-level ``tools`` and ``common`` packages and our
    wheel install together: ``vecu --help`` exits 0, the dummy's ``tools.MARK`` and
    ``common.MARK`` are intact, ``vecu.tools`` is ours; the wheel's RECORD holds only
    ``vecu/`` and its dist-info; site-packages has ``vecu/`` and none of the five names;
  * the installed ``vecu dbc-doc`` writes nothing into site-packages: one sentence, exit 2.
"""

from __future__ import annotations

import os
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from test_fresh_install import Machine

ROOT = Path(__file__).resolve().parents[2]
FOLDERS = ("common", "dbc", "ecu", "plant", "tools")

DUMMY_PYPROJECT = """\
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "dummy-tools-common"
version = "1.0"

[tool.setuptools]
packages = ["tools", "common"]
"""

# by importlib: the dummy's ``tools`` and ``common`` are not ours (no import line to rewrite)
DUMMY_CHECK = """\
import importlib
tools, common, ours = map(importlib.import_module, ("tools", "common", "vecu.tools"))
assert (tools.MARK, common.MARK) == ("dummy tools", "dummy common"), (tools, common)
assert "dummy" not in ours.__file__ and "site-packages" in ours.__file__
print("dummy intact")
"""


def _setuptools() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"
    ]


def test_pyproject_names_every_package_folder():
    cfg = _setuptools()
    assert cfg["package-dir"] == {"vecu": "vecu", **{f"vecu.{p}": p for p in FOLDERS}}
    found = ["vecu"]
    for top in FOLDERS:
        for init in sorted((ROOT / top).rglob("__init__.py")):
            found.append(".".join(("vecu", *init.parent.relative_to(ROOT).parts)))
    assert sorted(cfg["packages"]) == sorted(found), "run the namespace codemod again"
    for key in cfg["package-data"]:
        assert key in cfg["packages"], key


@pytest.fixture(scope="module")
def beside(tmp_path_factory) -> tuple[Machine, Path]:
    """A fresh venv with the dummy distribution, then our wheel: (machine, our wheel)."""
    m = Machine(tmp_path_factory.mktemp("beside"))
    dummy = m.tmp / "dummy"
    for pkg in ("tools", "common"):
        (dummy / pkg).mkdir(parents=True)
        (dummy / pkg / "__init__.py").write_text(f'MARK = "dummy {pkg}"\n')
    (dummy / "pyproject.toml").write_text(DUMMY_PYPROJECT)
    m.sh(f"pip install --quiet {dummy}")
    m.sh(f"pip wheel --quiet --no-deps --wheel-dir {m.tmp / 'wheels'} {m.src}")
    (wheel,) = (m.tmp / "wheels").glob("vecu-*.whl")
    m.sh(f"pip install --quiet {wheel}")
    return m, wheel


@pytest.mark.slow
def test_both_distributions_work_side_by_side(beside):
    m, _ = beside
    assert "usage: vecu" in m.sh("vecu --help")
    assert "dummy intact" in m.python(DUMMY_CHECK)
    ours = sorted(p.name for p in m.site.iterdir() if p.name in (*FOLDERS, "vecu"))
    assert ours == ["common", "tools", "vecu"]  # the dummy's two and ours
    assert not any((m.site / p).exists() for p in ("ecu", "plant", "dbc"))


@pytest.mark.slow
def test_the_wheel_holds_only_vecu(beside):
    _, wheel = beside
    with zipfile.ZipFile(wheel) as z:
        record = next(n for n in z.namelist() if n.endswith(".dist-info/RECORD"))
        rows = z.read(record).decode().splitlines()
        top_level = next((n for n in z.namelist() if n.endswith("top_level.txt")), None)
        if top_level:
            assert z.read(top_level).decode().split() == ["vecu"]
    tops = {row.split(",", 1)[0].split("/", 1)[0] for row in rows if row}
    assert {t for t in tops if not t.endswith((".dist-info", ".data"))} == {"vecu"}
    assert any(row.startswith("vecu/dbc/") and ".dbc," in row for row in rows)


@pytest.mark.slow
def test_dbc_doc_writes_nothing_into_site_packages(beside):
    m, _ = beside
    shipped = m.site / "vecu" / "dbc"  # LAYOUT.md ships as package data: it must stay as it is

    def state() -> dict[str, tuple[int, int]]:
        return {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in shipped.iterdir()}

    before = state()
    *said, rc = m.sh("vecu dbc-doc 2>&1; echo $?").splitlines()
    assert rc == "2" and len(said) == 1 and "--stdout" in said[0], said
    assert state() == before
    assert "# Bus contract" in m.sh("vecu dbc-doc --stdout")
