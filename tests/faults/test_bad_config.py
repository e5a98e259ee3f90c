"""Bad configuration, DBC, log file or fault spec: one clear sentence and exit status 2.

Pass criterion for each case: ``tools.cli.main([...])`` returns 2, stderr is exactly one
line that names the problem, and nothing is printed on stdout (no traceback, no warning
about a bus left open).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vecu.ecu.observer.params import PARAMS_DIR
from vecu.tools.cli import main

DATA = Path(__file__).parent.parent / "data" / "faults"
SHIPPED = PARAMS_DIR / "cr_vehicle2.toml"


def _variant(tmp_path: Path, name: str, edit) -> Path:
    lines = SHIPPED.read_text().splitlines()
    out = tmp_path / f"{name}.toml"
    out.write_text("\n".join(edit(lines)) + "\n")
    return out


def _replace(key: str, value: str | None):
    pat = re.compile(rf"^{key}\s*=")

    def edit(lines):
        out = []
        for line in lines:
            if pat.match(line):
                if value is None:
                    continue
                line = f"{key} = {value}"
            out.append(line)
        return out

    return edit


PARAM_CASES = {
    "wrong_type": (_replace("mass", '"heavy"'), "mass"),
    "missing": (_replace("izz", None), "izz"),
    "negative_mass": (_replace("mass", "-1093.3"), "mass"),
}


def _one_line_error(capsys, argv, needle: str) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    return lines[0]


@pytest.mark.parametrize("case", sorted(PARAM_CASES))
@pytest.mark.parametrize("command", ["run", "ecu"])
def test_bad_observer_parameters(tmp_path, capsys, case, command):
    edit, needle = PARAM_CASES[case]
    path = _variant(tmp_path, case, edit)
    extra = ["--out", str(tmp_path / "out"), "--model", "twotrack"] if command == "run" else []
    extra += ["--interface", "virtual", "--channel", "bad-config"] if command == "ecu" else []
    _one_line_error(capsys, [command, "--params", str(path), *extra], needle)


def test_missing_parameter_file(tmp_path, capsys):
    _one_line_error(capsys, ["run", "--params", str(tmp_path / "nope.toml")], "nope.toml")


@pytest.mark.parametrize("command", [["dbc-doc"], ["dump", "--dbc"]])
def test_broken_dbc(tmp_path, capsys, command):
    argv = [*command, str(DATA / "broken.dbc")]
    if command[0] == "dump":
        argv.append(str(DATA / "mixed.toml"))  # never read: the DBC fails first
    _one_line_error(capsys, argv, "broken.dbc")


def test_missing_log_file(tmp_path, capsys):
    _one_line_error(capsys, ["dump", str(tmp_path / "missing.log")], "missing.log")


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("drop", "needs a rate"),
        ("explode=0.1", "not a fault kind"),
        ("drop=2", "rate must be in [0, 1]"),
        ("flood:count=3", "needs id"),
        (str(DATA / "bad_rate.toml"), "must be a number"),
        ("/nonexistent/faults.toml", "does not exist"),
    ],
)
def test_bad_fault_spec(tmp_path, capsys, spec, needle):
    _one_line_error(capsys, ["run", "--faults", spec, "--out", str(tmp_path / "o")], needle)
