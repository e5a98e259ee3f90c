"""An output path that cannot be written is refused before the work starts, in one sentence
naming the path and the option; an output that is one of the inputs is refused and the input
stays byte for byte as it was."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vecu import dbc
from vecu.ecu.observer.params import PARAMS_DIR

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import LOG, digest, leftovers, one_sentence

# name -> (command line with OUT for the output, option, "file"|"dir", the work it must not start)
COMMANDS = {
    "dump --log": (["dump", str(LOG), "-q", "--log", "OUT.log"], "--log", "file",
                   "vecu.tools.cli.commands.dump.dump"),
    "ecu --summary-json": (["ecu", "--duration", "0.1", "--summary-json", "OUT.json"],
                           "--summary-json", "file", "vecu.tools.cli.commands.ecu.open_bus"),
    "bench --out": (["bench", "--quick", "--only", "codec", "--out", "OUT.json"], "--out",
                    "file", "vecu.tools.bench.suite.run_all"),
    "hil-check --junit": (["hil-check", "--junit", "OUT.xml"], "--junit", "file",
                          "vecu.tools.cli.commands.hil_check.open_bus"),
    "hil-check --json": (["hil-check", "--json", "OUT.json"], "--json", "file",
                         "vecu.tools.cli.commands.hil_check.open_bus"),
    "run --out": (["run", "--model", "twotrack", "--duration", "0.5", "--no-report", "--out",
                   "OUT"], "--out", "dir", "vecu.tools.cli.commands.run.EmbeddedRun"),
    "report --out": (["report", "RUN", "--out", "OUT"], "--out", "dir",
                     "vecu.tools.report.build.stream_run"),
}  # fmt: skip


def _argv(argv: list[str], out: Path, run: Path) -> list[str]:
    res = []
    for a in argv:
        if a.startswith("OUT"):
            a = str(out)
        elif a == "RUN":
            a = str(run)
        res.append(a)
    return res


def _suffix(argv: list[str]) -> str:
    return next(a for a in argv if a.startswith("OUT"))[3:]


@pytest.mark.parametrize("where", ["folder_or_file", "under_a_file", "not_permitted"])
@pytest.mark.parametrize("name", list(COMMANDS))
def test_unwritable_output_is_refused_before_the_work(vecu, tmp_path, no_work, name, where):
    argv, option, kind, work = COMMANDS[name]
    no_work(work)
    blocker = tmp_path / "blocker"
    sfx = _suffix(argv)
    if where == "folder_or_file":  # a folder where a file goes, a file where a folder goes
        out = tmp_path / f"taken{sfx}"
        out.mkdir() if kind == "file" else out.write_text("keep")
        needle = "is a folder" if kind == "file" else "is a file, not a folder"
    elif where == "under_a_file":
        blocker.write_text("keep")
        out = blocker / f"x{sfx}"
        needle = "is a file, not a folder"
    else:
        out = Path("/sys") / f"vecu-robust{sfx}"  # refused to root too
        needle = "/sys"
    run = tmp_path / "run"
    run.mkdir()
    before = {p: digest(p) for p in tmp_path.rglob("*") if p.is_file()}
    rc, _, err = vecu(_argv(argv, out, run))
    assert rc == 2
    one_sentence(err, option, needle)
    assert {p: digest(p) for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not leftovers(tmp_path)
    assert not (run / "report").exists()  # no folder made for nothing


def _params_copy(tmp_path: Path) -> Path:
    p = tmp_path / "car.toml"
    shutil.copy(PARAMS_DIR / "cr_vehicle2.toml", p)
    return p


@pytest.mark.parametrize(
    "case", ["dump LOG", "dump hard link", "bench", "ecu", "hil-check", "report"]
)
def test_output_that_is_an_input_is_refused(vecu, tmp_path, no_work, case):
    if case.startswith("dump"):
        src = tmp_path / "in.log"
        shutil.copy(LOG, src)
        out = src
        if case == "dump hard link":
            out = tmp_path / "same.log"
            os.link(src, out)
        argv, option, needle, work = (
            ["dump", src, "--log", out],
            "--log",
            "LOG",
            "vecu.tools.cli.commands.dump.dump",
        )
    elif case == "bench":
        src = out = tmp_path / "old.json"
        src.write_text('{"figures": {}}\n')
        argv = ["bench", "--quick", "--only", "codec", "--compare", src, "--out", out]
        option, needle, work = "--out", "--compare", "vecu.tools.bench.suite.run_all"
    elif case == "ecu":
        src = out = _params_copy(tmp_path)
        argv = ["ecu", "--params", src, "--summary-json", out, "--duration", "0.1"]
        option, needle, work = "--summary-json", "--params", "vecu.tools.cli.commands.ecu.open_bus"
    elif case == "hil-check":
        src = out = tmp_path / "tol.toml"
        src.write_text("")
        argv = ["hil-check", "--tolerances", src, "--json", out]
        work = "vecu.tools.cli.commands.hil_check.open_bus"
        option, needle = "--json", "--tolerances"
    else:
        src = out = tmp_path / "run"
        src.mkdir()
        (src / "estimates.csv").write_text("t,valid\n")
        argv = ["report", src, "--out", out]
        option, needle, work = "--out", "RUN", "vecu.tools.report.build.stream_run"
    no_work(work)
    files = [src / "estimates.csv"] if src.is_dir() else [src]
    before = [digest(f) for f in files]
    rc, _, err = vecu(argv)
    assert rc == 2
    one_sentence(err, option, "is also the input given as", needle)
    assert [digest(f) for f in files] == before
    assert not leftovers(tmp_path)


def test_a_failed_report_leaves_no_folder_behind(vecu, tmp_path):
    not_a_run = tmp_path / "empty"
    not_a_run.mkdir()
    rc, _, err = vecu(["report", str(not_a_run), "--out", str(tmp_path / "new" / "report")])
    assert rc == 2
    one_sentence(err, "not a vecu run folder")
    rc, _, err = vecu(["report", str(not_a_run)])  # the default: RUN/report
    assert rc == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]
    assert list(not_a_run.iterdir()) == []


def test_junit_and_json_on_one_path_are_refused(vecu, tmp_path, no_work):
    no_work("vecu.tools.cli.commands.hil_check.open_bus")
    out = tmp_path / "report.txt"
    rc, _, err = vecu(["hil-check", "--junit", out, "--json", out])
    assert rc == 2
    one_sentence(err, "--junit and --json", "same file")


# --- a read-only file system (a bind mount in a private mount namespace) ------------------
def _unshare_ro(folder: Path, argv: list[str]) -> subprocess.CompletedProcess:
    inner = (
        f'mount --bind "{folder}" "{folder}" && mount -o remount,bind,ro "{folder}" "{folder}"'
        ' && exec "$0" -m vecu.tools.cli "$@"'
    )
    return subprocess.run(
        ["unshare", "-m", "sh", "-c", inner, sys.executable, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(dbc.__file__).resolve().parents[1],
    )


@pytest.fixture(scope="module")
def read_only_works(tmp_path_factory):
    d = tmp_path_factory.mktemp("ro")
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c",
         f'mount --bind "{d}" "{d}" && mount -o remount,bind,ro "{d}" "{d}" && ! touch "{d}/x"'],
        capture_output=True, timeout=30,
    ) if shutil.which("unshare") else None  # fmt: skip
    if probe is None or probe.returncode != 0:
        pytest.skip("cannot make a read-only bind mount here (needs unshare -m and mount)")
    return True


@pytest.mark.parametrize("name", list(COMMANDS))
def test_read_only_file_system_is_one_sentence(tmp_path, read_only_works, name):
    argv, option, _kind, _ = COMMANDS[name]
    ro = tmp_path / "ro"
    ro.mkdir()
    run = tmp_path / "run"
    run.mkdir()
    out = ro / f"out{_suffix(argv)}"
    res = _unshare_ro(ro, _argv(argv, out, run))
    assert res.returncode == 2, res.stderr
    one_sentence(res.stderr, option, "read-only file system")
    assert list(ro.iterdir()) == []
