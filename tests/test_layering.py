"""Which package may import which (README "Layering"), checked statically on the source.

    tools  -> plant, ecu, common, dbc
    plant  -> common, dbc           (the plant is another supplier: nothing from the ECU)
    ecu    -> common, dbc           (only the ECU: nothing from the plant or the tools)
    common -> nothing of ours       dbc -> nothing of ours

Every ``import`` / ``from ... import`` in every module (at any depth: lazy imports in functions
count), relative imports resolved, and ``importlib.import_module("...")`` / ``__import__("...")``
with a literal name. Pure AST: nothing is imported, so it runs in milliseconds.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = ("tools", "plant", "ecu", "common", "dbc")
ALLOWED: dict[str, set[str]] = {
    "tools": {"tools", "plant", "ecu", "common", "dbc"},
    "plant": {"plant", "common", "dbc"},
    "ecu": {"ecu", "common", "dbc"},
    "common": {"common"},
    "dbc": {"dbc"},
}
# Known exceptions, each named: (importing file, imported module) -> why, and when it goes.
KNOWN_EXCEPTIONS: dict[tuple[str, str], str] = {}


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, root: Path = ROOT) -> list[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    me = _module_name(path, root).split(".")
    package = me if path.name == "__init__.py" else me[:-1]
    out: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            if node.module and node.module != "vecu":  # from vecu import ecu: ecu
                out.append(".".join([*base, node.module]))
            else:  # ``from .. import ecu``: the names are the modules
                out.extend(".".join([*base, alias.name]) for alias in node.names)
        elif isinstance(node, ast.Call) and node.args:
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
            arg = node.args[0]
            literal = isinstance(arg, ast.Constant) and isinstance(arg.value, str)
            if name in ("import_module", "__import__") and literal:
                out.append(arg.value)
    # the folders' names: vecu.ecu.x is the module ecu.x of the folder ecu/
    return [m.removeprefix("vecu.") for m in out]


def violations(root: Path = ROOT) -> list[tuple[str, str]]:
    """(file, imported module) pairs that break ``ALLOWED``, over every package in ``OURS``."""
    bad: list[tuple[str, str]] = []
    for pkg in OURS:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            for mod in imported_modules(path, root):
                top = mod.split(".")[0]
                if top in OURS and top not in ALLOWED[pkg]:
                    bad.append((rel, mod))
    return sorted(set(bad))


def test_no_package_imports_against_the_layering():
    found = violations()
    unexpected = [v for v in found if v not in KNOWN_EXCEPTIONS]
    assert not unexpected, "imports against the layering (README 'Layering'): " + ", ".join(
        f"{f} imports {m}" for f, m in unexpected
    )


def test_known_exceptions_are_still_needed():
    """A stale allow-list entry fails: delete it once its import is gone."""
    found = set(violations())
    stale = [
        f"{f} -> {m} ({why})" for (f, m), why in KNOWN_EXCEPTIONS.items() if (f, m) not in found
    ]
    assert not stale, "remove these KNOWN_EXCEPTIONS entries: " + "; ".join(stale)


def test_the_plant_model_package_is_free_of_the_ecu():
    """The two-track plant, by name: no exception may ever cover plant/models."""
    for path in sorted((ROOT / "plant" / "models").rglob("*.py")):
        tops = {m.split(".")[0] for m in imported_modules(path)}
        assert "ecu" not in tops and "tools" not in tops, path


@pytest.mark.parametrize(
    ("source", "name", "expected"),
    [
        ("from vecu import ecu\n", "plant/a.py", ("plant/a.py", "ecu")),
        ("from vecu.ecu.observer import uio\n", "plant/a.py", ("plant/a.py", "ecu.observer")),
        ("def f():\n    from vecu.tools import cli\n", "ecu/a.py", ("ecu/a.py", "tools")),
        (
            "import importlib\nimportlib.import_module('plant.x')\n",
            "ecu/a.py",
            ("ecu/a.py", "plant.x"),
        ),
        ("from vecu import dbc\n", "common/a.py", ("common/a.py", "dbc")),
    ],
)
def test_the_checker_sees_each_kind_of_import(tmp_path, source, name, expected):
    for pkg in OURS:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / name).write_text(source)
    assert expected in violations(tmp_path)


def test_the_checker_accepts_the_allowed_directions(tmp_path):
    for pkg in OURS:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "tools" / "a.py").write_text("from vecu import plant, ecu, common, dbc\n")
    (tmp_path / "plant" / "a.py").write_text(
        "from vecu.common.jit import kernel\nfrom vecu import dbc\n"
    )
    (tmp_path / "ecu" / "a.py").write_text(
        "from vecu.common.errors import ConfigError\nfrom vecu import dbc\n"
    )
    (tmp_path / "common" / "a.py").write_text("from . import errors\nimport numpy\n")
    assert violations(tmp_path) == []


def test_relative_imports_resolve_inside_their_package(tmp_path):
    (tmp_path / "plant" / "models").mkdir(parents=True)
    init = tmp_path / "plant" / "models" / "__init__.py"
    init.write_text("from .twotrack import TwoTrackModel\nfrom .. import truth\n")
    mod = tmp_path / "plant" / "models" / "eqs.py"
    mod.write_text("from . import base\nfrom ..sensors import imu\n")
    assert imported_modules(init, tmp_path) == ["plant.models.twotrack", "plant.truth"]
    assert imported_modules(mod, tmp_path) == ["plant.models.base", "plant.sensors"]
