"""Mutation bench: do the tests fail when the estimator or its monitors are wrong? (issue 21)

Each mutation of ``mutants.toml`` (beside this module) names a file, a source text that occurs
exactly once in it, its replacement, and the test node ids that must kill it. For each selected
mutation the repository is copied to a temporary folder (without .git, caches and build
output), that one text is replaced in the copy, and its tests run from the copy's root:

    python3 -m pytest -q -n0 -p no:cacheprovider -x NODEIDS

``python3 -m`` puts the copy's root first on sys.path, ahead of the editable install, and
PYTHONPATH says the same to any process a test starts; before it trusts a verdict the bench
checks that ``ecu``, ``plant``, ``tools``, ``common`` and ``dbc`` import from the copy.
Verdicts:
    killed     a listed test failed (pytest's exit status 1, or 2: an error while collecting)
    survived   every listed test passed: the tests do not see the mutation
    timeout    not done within --timeout seconds (its process group is killed)
    error      anything else: pytest's own error (a node id it cannot find, ...), an import
               from outside the copy, or a listed test that fails on the unmutated code
First the baseline: the unmutated copy runs every selected test once (``--no-baseline`` skips
it); a mutation whose tests fail there is not run (error: its kill would mean nothing).
numba compiles the kernels afresh in every copy whose ecu/, common/ or plant/ changed (its
cache key is their source, ``common.jit``): a minute or two each. The cache is the bench's own
(VECU_CACHE_DIR in its temporary folder): the user's is neither read nor pruned. One mutation
at a time (the kernels' compiles and the plant runs take a core each).

    python3 -m vecu.tools.bench.mutants [--only ID,...] [--json OUT] [--timeout S]
        [--mutants FILE] [--no-baseline] [--list]

Writes OUT (default docs/mutants.json, rewritten after every mutation: settings, commit,
baseline, one row per mutation with its id, description, file, status, runtime and the tests
that failed) and one line per mutation on stdout; progress on stderr. Exit status 0: every
mutation killed; 1: one survived, timed out or could not be judged; 2: a user's mistake (an
unknown ID, a list whose text does not occur exactly once, a bad option), one sentence. Not a
test: ``tests/bench/test_mutants_list.py`` checks the list (texts and node ids) in CI.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vecu.common.tomlread import read_toml
from vecu.tools.cli.errors import UserError

ROOT = Path(__file__).resolve().parents[2]
LIST = Path(__file__).with_name("mutants.toml")
DEFAULT_JSON = ROOT / "docs" / "mutants.json"
DEFAULT_TIMEOUT = 900.0  # [s] per mutation: a fresh numba compile (~2 min) and its tests
PYTEST = ("-m", "pytest", "-q", "-n0", "-p", "no:cacheprovider")
# not copied: at the top level (version control, outputs, build products) and anywhere (caches)
SKIP_TOP = {".git", "runs", "campaigns", "build", "dist", ".venv"}
SKIP_ANY = {"__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis", ".mypy_cache"}
SKIP_SUFFIX = (".pyc", ".nbi", ".nbc", ".egg-info")
# must import from the copy
PACKAGES = ("vecu", "vecu.ecu", "vecu.plant", "vecu.tools", "vecu.common", "vecu.dbc")
KEYS = ("id", "description", "file", "find", "replace", "tests")
ID_RE = re.compile(r"[a-z0-9][a-z0-9_-]*")
FAILED_RE = re.compile(r"^(?:FAILED|ERROR) (.+?)(?: - |$)", re.MULTILINE)  # its node id


@dataclass(frozen=True)
class Mutant:
    """One mutation: replace ``find`` (exactly once in ``file``) by ``replace``."""

    id: str
    description: str
    file: str  # relative to the repository's root, with /
    find: str
    replace: str
    tests: tuple[str, ...]  # pytest node ids that must fail on it


def load_mutants(path: Path = LIST) -> list[Mutant]:
    """The list of ``path`` (``[[mutant]]`` tables with the keys of KEYS), checked."""
    where = f"mutation list {path}"
    try:
        doc = read_toml(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{where} cannot be read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{where} is not valid TOML ({exc})") from None
    rows = doc.get("mutant")
    if set(doc) != {"mutant"} or not isinstance(rows, list) or not rows:
        raise UserError(f"{where} must hold [[mutant]] tables and nothing else")
    out: list[Mutant] = []
    for i, row in enumerate(rows):
        name = row.get("id", f"number {i + 1}") if isinstance(row, dict) else f"number {i + 1}"
        if not isinstance(row, dict) or set(row) != set(KEYS):
            raise UserError(f"{where}: mutation {name} must have exactly the keys {KEYS}")
        text = [row[k] for k in KEYS[:5]]
        if not all(isinstance(v, str) and v for v in text):
            raise UserError(f"{where}: mutation {name}: {KEYS[:5]} must be non-empty strings")
        tests = row["tests"]
        if not isinstance(tests, list) or not tests or not all(isinstance(t, str) for t in tests):
            raise UserError(f"{where}: mutation {name}: tests must be a list of pytest node ids")
        if not ID_RE.fullmatch(row["id"]) or any(m.id == row["id"] for m in out):
            raise UserError(f"{where}: mutation id {row['id']!r} is not a new lower-case name")
        if row["find"] == row["replace"]:
            raise UserError(f"{where}: mutation {name} replaces its text by itself")
        if Path(row["file"]).is_absolute() or ".." in Path(row["file"]).parts:
            raise UserError(f"{where}: mutation {name}: file must be relative to the repository")
        out.append(Mutant(*text, tests=tuple(tests)))
    return out


def problems(mutants: list[Mutant], root: Path = ROOT) -> list[str]:
    """One sentence per mutation whose text does not occur exactly once in its file."""
    out = []
    for m in mutants:
        try:
            n = (root / m.file).read_text(encoding="utf-8").count(m.find)
        except OSError as exc:
            out.append(f"mutation {m.id}: {m.file} cannot be read ({exc.strerror})")
            continue
        if n != 1:
            out.append(f"mutation {m.id}: its text occurs {n} times in {m.file}, not once")
    return out


def select(mutants: list[Mutant], only: str | None) -> list[Mutant]:
    if not only:
        return mutants
    ids = [s.strip() for s in only.split(",") if s.strip()]
    known = {m.id for m in mutants}
    for i in ids:
        if i not in known:
            raise UserError(f"--only: no mutation {i!r}; the ids are {', '.join(sorted(known))}")
    return [m for m in mutants if m.id in ids]


def _skip(folder: str, names: list[str]) -> set[str]:
    top = Path(folder).resolve() == ROOT
    return {n for n in names if n in SKIP_ANY or n.endswith(SKIP_SUFFIX) or (top and n in SKIP_TOP)}


def copy_tree(dst: Path) -> Path:
    """The repository (ROOT) copied to ``dst`` without .git, caches and build output."""
    shutil.copytree(ROOT, dst, ignore=_skip, symlinks=True)
    return dst


def apply(copy: Path, m: Mutant) -> None:
    """Replace the mutation's text in the copy (it must occur exactly once)."""
    path = copy / m.file
    text = path.read_text(encoding="utf-8")
    if text.count(m.find) != 1:
        raise UserError(f"mutation {m.id}: its text occurs {text.count(m.find)} times in {m.file}")
    path.write_text(text.replace(m.find, m.replace), encoding="utf-8")


def _env(copy: Path, cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(copy), env.get("PYTHONPATH")) if p)
    env["VECU_CACHE_DIR"] = str(cache)  # the bench's own numba cache
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # nothing of the copy outlives it
    return env


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float):
    """(exit status or None on timeout, output, seconds) of ``cmd`` in its own process group."""
    t0 = time.monotonic()
    pipe, out = subprocess.PIPE, subprocess.STDOUT
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=pipe, stderr=out, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout)
        rc: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        rc = None
    except BaseException:  # interrupted: its tests go with it
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise
    return rc, out, time.monotonic() - t0


def imports_from_copy(copy: Path, env: dict[str, str]) -> str | None:
    """None when every package of PACKAGES imports from ``copy``, else the reason."""
    code = "import importlib\n" + "".join(
        f"print(importlib.import_module({p!r}).__file__)\n" for p in PACKAGES
    )
    rc, out, _ = _run([sys.executable, "-c", code], copy, env, 120.0)
    files = out.split()
    if rc != 0 or len(files) != len(PACKAGES):
        return f"the packages do not import in the copy: {out.strip()[-300:]}"
    for name, f in zip(PACKAGES, files, strict=True):
        if not Path(f).resolve().is_relative_to(copy.resolve()):
            return f"{name} imports from {f}, not from the copy"
    return None


def matching(node: str, ids: list[str]) -> list[str]:
    """The ids of ``ids`` that node id ``node`` selects (itself, its tests, its parameters)."""
    return [
        i
        for i in ids
        if i == node or i.startswith((node + "::", node + "[", node.rstrip("/") + "/"))
    ]


def _tail(out: str, n: int = 15) -> str:
    return "\n".join(out.strip().splitlines()[-n:])


def run_tests(copy: Path, tests: list[str], env: dict[str, str], timeout: float, first: bool):
    """(exit status, failed node ids, seconds, output tail) of the tests in the copy; a run
    ended by a signal the bench did not send (another process's) is run once more."""
    cmd = [sys.executable, *PYTEST, *(["-x"] if first else []), *tests]
    rc, out, secs = _run(cmd, copy, env, timeout)
    if rc is not None and rc < 0:
        print(
            f"mutants: pytest ended by signal {-rc}, not by the bench: once more", file=sys.stderr
        )
        rc, out, more = _run(cmd, copy, env, timeout)
        secs += more
    return rc, sorted(set(FAILED_RE.findall(out))), secs, _tail(out)


def verdict(rc: int | None) -> str:
    if rc is None:
        return "timeout"
    return {0: "survived", 1: "killed", 2: "killed"}.get(rc, "error")


def baseline(work: Path, tests: list[str], cache: Path, timeout: float) -> dict[str, Any]:
    """Every selected test on the unmutated copy."""
    copy = copy_tree(work / "baseline")
    env = _env(copy, cache)
    reason = imports_from_copy(copy, env)
    if reason:
        return {"ok": False, "error": reason, "failed": [], "runtime_s": 0.0}
    rc, failed, secs, tail = run_tests(copy, tests, env, timeout, first=False)
    shutil.rmtree(copy, ignore_errors=True)
    row = {"ok": rc == 0, "failed": failed, "runtime_s": secs, "output": tail if rc else ""}
    if rc not in (0, 1):  # not a test's failure: pytest could not run them
        row["error"] = f"pytest exit status {rc}"
    return row


def _row(m: Mutant) -> dict[str, Any]:
    return {"id": m.id, "description": m.description, "file": m.file, "tests": list(m.tests)}


def run_mutant(work: Path, m: Mutant, cache: Path, timeout: float) -> dict[str, Any]:
    """Copy, mutate, run its tests; the row of the JSON."""
    t0 = time.monotonic()
    copy = copy_tree(work / m.id)
    row = _row(m)
    try:
        apply(copy, m)
        env = _env(copy, cache)
        reason = imports_from_copy(copy, env)
        if reason:
            return row | {"status": "error", "note": reason, "runtime_s": time.monotonic() - t0}
        rc, failed, _secs, tail = run_tests(copy, list(m.tests), env, timeout, first=True)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    row |= {"status": verdict(rc), "returncode": rc, "failed": failed}
    row["runtime_s"] = time.monotonic() - t0
    if rc == 2:
        row["note"] = "an error while collecting (the mutation broke an import)"
    if row["status"] == "error":
        why = f"ended by signal {-rc}" if rc is not None and rc < 0 else f"exit status {rc}"
        row["note"] = f"pytest {why}: {tail}"
    return row


def _git(*args: str) -> str:
    out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)
    return out.stdout.strip()


def git_commit() -> dict[str, Any]:
    """The checkout's commit and whether its tracked files differ from it."""
    try:
        head, status = _git("rev-parse", "HEAD"), _git("status", "--porcelain", "-uno")
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": head or None, "dirty": bool(status)}


def line(row: dict[str, Any]) -> str:
    by = ", ".join(row.get("failed", [])[:1]) or row.get("note", "")[:120].replace("\n", " ")
    return f"{row['id']:<22} {row['status'].upper():<9} {row['runtime_s']:7.1f} s  {by}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python3 -m vecu.tools.bench.mutants",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--only", help="comma-separated mutation ids (default: all)")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="JSON output")
    ap.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT,
        help=f"seconds per mutation ({DEFAULT_TIMEOUT:g})",
    )
    ap.add_argument("--mutants", type=Path, default=LIST, help="the mutation list (TOML)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    ap.add_argument("--list", action="store_true", help="print the ids and exit")
    args = ap.parse_args(argv)
    try:
        from vecu.tools.cli.fileio import check_output_file, write_json

        if not (args.timeout > 0 and args.timeout < 1e6):
            raise UserError(f"--timeout must be in (0, 1e6) seconds, got {args.timeout:g}")
        chosen = select(load_mutants(args.mutants), args.only)
        bad = problems(chosen)
        if bad:
            raise UserError(bad[0] + (f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""))
        if args.list:
            for m in chosen:
                print(f"{m.id:<22} {m.file:<34} {m.description}")
            return 0
        check_output_file(args.json, "--json")
    except UserError as exc:
        print(f"mutants: {exc}", file=sys.stderr)
        return 2
    t_start = time.monotonic()
    doc: dict[str, Any] = {
        "meta": {
            "python": platform.python_version(),
            "timeout_s": args.timeout,
            "pytest": " ".join(PYTEST),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        | git_commit(),
        "baseline": None,
        "mutants": [],
    }
    try:
        with tempfile.TemporaryDirectory(prefix="vecu-mutants-") as tmp:
            work = Path(tmp)
            cache = work / "numba-cache"
            broken: list[str] = []
            if not args.no_baseline:
                tests = list(dict.fromkeys(t for m in chosen for t in m.tests))
                print(f"baseline: {len(tests)} tests on the unmutated code", file=sys.stderr)
                base = baseline(work, tests, cache, args.timeout * 2)
                doc["baseline"] = base
                write_json(args.json, doc)
                if "error" in base:
                    print(
                        f"mutants: the baseline could not run ({base['error']}):\n"
                        f"{base.get('output', '')}",
                        file=sys.stderr,
                    )
                    return 2
                broken = base["failed"]
                print(
                    f"baseline: {'passed' if base['ok'] else 'FAILED ' + ', '.join(broken)} "
                    f"({base['runtime_s']:.0f} s)"
                )
            for i, m in enumerate(chosen, 1):
                print(f"[{i}/{len(chosen)}] {m.id}: {m.file}", file=sys.stderr)
                fails = [f for t in m.tests for f in matching(t, broken)]
                if fails:
                    note = f"fails on the unmutated code: {', '.join(fails)}"
                    row = _row(m) | {"status": "error", "runtime_s": 0.0, "note": note}
                else:
                    row = run_mutant(work, m, cache, args.timeout)
                doc["mutants"].append(row)
                doc["meta"]["runtime_s"] = time.monotonic() - t_start
                write_json(args.json, doc)
                print(line(row), flush=True)
    except KeyboardInterrupt:
        print("mutants: interrupted", file=sys.stderr)
        return 130
    rows = doc["mutants"]
    counts = {
        s: sum(r["status"] == s for r in rows) for s in ("killed", "survived", "timeout", "error")
    }
    print(
        ", ".join(f"{n} {s}" for s, n in counts.items())
        + f" of {len(rows)} in {time.monotonic() - t_start:.0f} s; wrote {args.json}"
    )
    return 0 if counts["killed"] == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
