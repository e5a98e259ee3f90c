"""The ``vecu`` parser is built from a light table; each command imports only its own module.

Pass criteria:
  * ``vecu --help`` lists every command of the table and imports no subcommand module, and
    none of numba, numpy, python-can, cantools, matplotlib, scipy, ``ecu``, ``plant``;
  * the table's name and one-line help match each module's ``NAME`` and ``HELP``, and
    ``vecu NAME --help`` shows the module's full description and options;
  * ``vecu dbc-doc --help`` imports no other subcommand module;
  * ``vecu ecu --help`` and a short real ``vecu ecu`` run import nothing of ``plant``,
    matplotlib or scipy (scipy is blocked in the subprocess; numba's own optional attempt is
    the only one allowed);
  * Ctrl-C while a subcommand module is imported: "vecu NAME: interrupted", exit 130.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from vecu.tools.cli import entry
from vecu.tools.cli.commands import COMMANDS

ROOT = Path(__file__).resolve().parents[2]

# Runs tools.cli.main in a subprocess; BLOCKED packages cannot be imported (each attempt is
# recorded with the file that made it); prints the loaded modules as JSON on the last line.
PROBE = """\
import json, sys
BLOCKED = {blocked!r}
attempts = []

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.removeprefix("vecu.").split(".")[0] not in BLOCKED:
            return None
        f = sys._getframe(1)
        while f and ("importlib" in f.f_code.co_filename):
            f = f.f_back
        attempts.append([name, f.f_code.co_filename if f else "?"])
        raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)

sys.meta_path.insert(0, Blocker())
from vecu.tools.cli import main
try:
    rc = main(sys.argv[1:])
except SystemExit as exc:
    rc = exc.code
print(json.dumps({{"modules": sorted(sys.modules), "attempts": attempts}}))
sys.exit(rc)
"""


def _probe(args: list[str], blocked: tuple[str, ...] = (), timeout: float = 300):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run(
        [sys.executable, "-c", PROBE.format(blocked=set(blocked)), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert res.returncode == 0, res.stderr
    *out, last = res.stdout.splitlines()
    info = json.loads(last)
    return "\n".join(out), set(info["modules"]), info["attempts"]


def _top(modules: set[str]) -> set[str]:
    return {m.removeprefix("vecu.").split(".")[0] for m in modules}


def _commands(modules: set[str]) -> set[str]:
    return {m for m in modules if m.startswith("vecu.tools.cli.commands.")}


def test_top_level_help_imports_no_command_and_nothing_heavy():
    out, modules, _ = _probe(["--help"])
    for name, row in COMMANDS.items():
        assert name in out and row.help.split()[0] in out
    assert _commands(modules) == set()
    heavy = {"numba", "numpy", "can", "cantools", "matplotlib", "scipy", "ecu", "plant"}
    assert _top(modules) & heavy == set()


@pytest.mark.parametrize("name", list(COMMANDS))
def test_table_matches_each_module_and_full_help(name, capsys):
    row = COMMANDS[name]
    mod = importlib.import_module(f"vecu.tools.cli.commands.{row.module}")
    declared = (mod.NAME, mod.HELP)
    assert declared == (name, row.help)
    assert callable(mod.add_arguments) and callable(mod.run)
    with pytest.raises(SystemExit) as exc:
        entry.main([name, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: vecu {name}")
    first = next(line for line in mod.DESCRIPTION.splitlines() if line.strip())
    assert first.strip() in out


def test_a_command_imports_only_its_own_module():
    out, modules, _ = _probe(["dbc-doc", "--help"])
    assert "usage: vecu dbc-doc" in out
    assert _commands(modules) == {"vecu.tools.cli.commands.dbc_doc"}


@pytest.mark.slow  # compiles the ECU's kernels where the cache is cold
def test_vecu_ecu_loads_nothing_of_the_plant_matplotlib_or_scipy(virtual_channel):
    blocked = ("plant", "matplotlib", "scipy")
    out, modules, attempts = _probe(["ecu", "--help"], blocked)
    assert "usage: vecu ecu" in out
    runs = _probe(
        ["ecu", "--interface", "virtual", "--channel", virtual_channel, "--duration", "0.2"],
        blocked,
    )
    assert "20 cycles" in runs[0]  # it really ran
    for _, mods, tried in ((out, modules, attempts), runs):
        assert _commands(mods) == {"vecu.tools.cli.commands.ecu"}
        assert _top(mods) & set(blocked) == set()
        numba_dir = str(Path(importlib.util.find_spec("numba").origin).parent)
        ours = [a for a in tried if not a[1].startswith(numba_dir)]
        assert ours == [], ours


def test_ctrl_c_while_importing_a_command(monkeypatch, capsys):
    def interrupted(name):
        raise KeyboardInterrupt

    monkeypatch.setattr(entry.importlib, "import_module", interrupted)
    assert entry.main(["run", "--duration", "1"]) == 130
    captured = capsys.readouterr()
    assert captured.err == "vecu run: interrupted\n" and captured.out == ""


def test_command_word_and_verbosity_are_found_before_parsing():
    assert entry.command_in(["-vv", "run", "--seed", "1"]) == "run"
    assert entry.command_in(["--verbose", "--help"]) is None
    assert entry.verbosity_in(["-v", "--verbose", "ecu", "-v"]) == 2
    assert entry.verbosity_in(["-vv", "run"]) == 2
