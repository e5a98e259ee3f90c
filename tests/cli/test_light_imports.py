"""``vecu COMMAND --help`` imports nothing heavy, and a replay of a candump log no asammdf.

Each check runs in a fresh interpreter (``sys.modules`` of this one holds everything): the
subprocess does the work and prints which of the heavy modules it loaded.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import can

from vecu.tools.cli.commands import COMMANDS

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
HEAVY = ("numpy", "numba", "scipy", "can", "cantools", "asammdf", "pandas", "matplotlib")

HELP_PROBE = """
import contextlib, io, json, sys
from vecu.tools.cli import main
loaded = {}
for name in sys.argv[1:]:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main([name, "--help"])
        except SystemExit:
            pass
    loaded[name] = [m for m in HEAVY if m in sys.modules]
print(json.dumps(loaded))
"""

RUN_PROBE = """
import contextlib, io, json, sys
from vecu.tools.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "loaded": [m for m in HEAVY if m in sys.modules]}))
"""


def _probe(code: str, *argv: str) -> dict:
    cmd = [sys.executable, "-c", f"HEAVY = {HEAVY!r}\n{code}", *argv]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_every_commands_help_imports_nothing_heavy():
    loaded = _probe(HELP_PROBE, *COMMANDS)
    assert loaded == {name: [] for name in COMMANDS}


def test_the_modes_written_out_are_the_ecus():
    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.cli import modes

    assert modes.MODE_NAMES == MODE_NAMES


def test_a_candump_replay_loads_no_asammdf(tmp_path):
    r = DATA / "replay"
    got = _probe(RUN_PROBE, "replay", str(r / "fixcar.log"), "--dbc", str(r / "fixcar.dbc"),
                 "--mapping", str(r / "fixcar.toml"), "--out", str(tmp_path / "out"))  # fmt: skip
    assert got["rc"] == 0
    assert "asammdf" not in got["loaded"] and "pandas" not in got["loaded"]
    assert "numba" in got["loaded"]  # the probe sees what the replay imported


def test_an_mf4_written_after_the_deferral_is_whole(tmp_path):
    out = tmp_path / "frames.mf4"
    got = _probe(RUN_PROBE, "dump", str(DATA / "inspect" / "frames.log"), "--log", str(out), "-q")
    assert got["rc"] == 0 and "asammdf" in got["loaded"]
    with can.LogReader(str(DATA / "inspect" / "frames.log")) as src, can.LogReader(str(out)) as mf4:
        a, b = list(src), list(mf4)
    assert [(m.arbitration_id, bytes(m.data)) for m in a] == [
        (m.arbitration_id, bytes(m.data)) for m in b
    ]
