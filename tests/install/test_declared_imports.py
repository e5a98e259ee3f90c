"""Every third-party import of the installed packages is declared in pyproject.toml (no network).

The sources of ``ecu/``, ``plant/``, ``tools/``, ``common/`` and ``dbc/`` are parsed with ``ast``.
Each import of a module that is neither stdlib (``sys.stdlib_module_names``) nor the
project's own is mapped to its distribution (``importlib.metadata.packages_distributions``).

Pass criteria:
  * an import that runs when its module is imported (module level, ``try`` blocks included;
    ``if TYPE_CHECKING:`` excluded) names a distribution of ``[project] dependencies``;
  * an import inside a function (lazy) names a distribution of the dependencies or of a
    user's extra (``fit``: scipy for the tire fit, ...; not ``test``);
  * the parse finds the project's known imports (numpy, python-can at module level; scipy
    lazily), so an empty scan cannot pass.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("ecu", "plant", "tools", "common", "dbc")


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _req_name(requirement: str) -> str:
    m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    assert m, requirement
    return _norm(m.group(1))


def declared() -> tuple[set[str], dict[str, set[str]]]:
    """(distributions of the dependencies, {extra: its distributions})."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    deps = {_req_name(r) for r in project["dependencies"]}
    extras = {
        k: {_req_name(r) for r in v} for k, v in project.get("optional-dependencies", {}).items()
    }
    return deps, extras


class _Imports(ast.NodeVisitor):
    """Top-level module names imported, split into eager (at import) and lazy (in a function)."""

    def __init__(self) -> None:
        self.eager: set[str] = set()
        self.lazy: set[str] = set()
        self._depth = 0

    def _add(self, name: str) -> None:
        (self.lazy if self._depth else self.eager).add(name.split(".")[0])

    def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        self._depth += 1
        self.generic_visit(node)
        self._depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
        if name == "TYPE_CHECKING":  # never runs
            for child in node.orelse:
                self.visit(child)
            return
        self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(alias.name)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level == 0 and node.module:
            self._add(node.module)


def third_party_imports(root: Path = ROOT) -> dict[str, dict[str, set[str]]]:
    """{"eager" | "lazy": {module name: files importing it}} over the installed packages."""
    own = {*PACKAGES, "vecu"}  # the folders, and the package that holds them
    found: dict[str, dict[str, set[str]]] = {"eager": {}, "lazy": {}}
    for pkg in PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            v = _Imports()
            v.visit(ast.parse(f.read_text(encoding="utf-8"), filename=str(f)))
            rel = f.relative_to(root).as_posix()
            for kind, names in (("eager", v.eager), ("lazy", v.lazy)):
                for name in names - own - set(sys.stdlib_module_names):
                    found[kind].setdefault(name, set()).add(rel)
    return found


def undeclared(root: Path = ROOT) -> list[str]:
    """One sentence per import whose distribution pyproject does not declare where it must."""
    deps, extras = declared()
    # the user's extras (not "test": what the test suite needs is no run-time option)
    user_extras = {k: v for k, v in extras.items() if k != "test"}
    optional = set().union(*user_extras.values())
    dists = packages_distributions()
    problems = []
    for kind, names in third_party_imports(root).items():
        allowed = deps if kind == "eager" else deps | optional
        for name, files in sorted(names.items()):
            where = ", ".join(sorted(files))
            dist = {_norm(d) for d in dists.get(name, [])}
            if not dist:
                problems.append(f"{name} ({where}): no installed distribution provides it")
            elif not dist & allowed:
                need = "the dependencies" if kind == "eager" else "the dependencies or an extra"
                extra = [k for k, v in user_extras.items() if dist & v]
                hint = f" (it is only in the extra {extra}: import it lazily)" if extra else ""
                problems.append(f"{name} ({where}, {kind}): {sorted(dist)} not in {need}{hint}")
    return problems


def test_every_third_party_import_is_declared():
    assert undeclared() == []


def test_the_scan_sees_the_known_imports():
    found = third_party_imports()
    assert {"numpy", "can", "cantools", "numba"} <= set(found["eager"])
    assert "scipy" in found["lazy"] and "scipy" not in found["eager"]
    assert "tools/identify/__init__.py" in found["lazy"]["scipy"]
    deps, extras = declared()
    assert "scipy" not in deps and "scipy" in extras["fit"] and "scipy" in extras["test"]
