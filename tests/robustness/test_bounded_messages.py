"""What a user's mistake puts on stderr is one printable line of bounded length (issue 23): a
DBC of control bytes or with a line of 50 MB is quoted as an excerpt (``common.dbcfiles.
parse_error``), any message is made one line at the command's boundary (``tools.cli.entry.
one_line``); cantools' "Overwriting message" lines and numpy's RuntimeWarnings do not reach
stderr; a parameter file that is not UTF-8 is a ConfigError for every caller of
``load_params``."""

from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import DATA, LOG, digest, one_sentence

from vecu.common.errors import ConfigError
from vecu.ecu.observer import load_params

MAX_MESSAGE_CHARS = 1000  # tools.cli.entry.MAX_MESSAGE_CHARS: an error line is at most this long

ROOT = Path(__file__).resolve().parents[2]
FIXCAR = DATA / "replay"
DBC_USERS = {
    "dump": ["dump", LOG, "--dbc", "F"],
    "replay": ["replay", FIXCAR / "fixcar.log", "--dbc", "F", "--mapping", FIXCAR / "fixcar.toml"],
    "mapping suggest": ["mapping", "suggest", "--dbc", "F"],
    "dbc-doc": ["dbc-doc", "--stdout", "F"],
}  # fmt: skip


def _argv(words: list, path: Path) -> list:
    return [path if w == "F" else w for w in words]


@pytest.fixture
def control_dbc(tmp_path) -> Path:
    """Bytes 1..31 and 127 at random: no NUL (so not refused as binary), valid UTF-8."""
    rnd = random.Random(1)
    p = tmp_path / "ctl.dbc"
    p.write_bytes(bytes(rnd.choice([*range(1, 32), 127]) for _ in range(3000)))
    return p


@pytest.mark.parametrize("cmd", list(DBC_USERS))
def test_a_dbc_of_control_bytes_is_quoted_printable(vecu, control_dbc, cmd):
    before = digest(control_dbc)
    rc, _, err = vecu(_argv(DBC_USERS[cmd], control_dbc))
    assert rc == 2
    line = one_sentence(err, "ctl.dbc", "cannot be parsed", "\\x")
    assert line.isprintable() and len(line) < 300, line
    assert digest(control_dbc) == before


@pytest.fixture(scope="module")
def long_line_dbc(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("long") / "long.dbc"
    head = 'VERSION ""\n\nBO_ 100 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|0] "" X\n\n'
    p.write_text(head + "BA_ " + "a" * 50_000_000 + " @\n")
    return p


@pytest.mark.parametrize("cmd", ["dump", "replay"])  # the strict and the lenient loader
def test_a_dbc_line_of_50_mb_is_quoted_as_an_excerpt(vecu, long_line_dbc, cmd):
    rc, _, err = vecu(_argv(DBC_USERS[cmd], long_line_dbc))
    assert rc == 2
    line = one_sentence(err, "long.dbc", "line 6", "BA_ >>!<<aaaa")
    assert len(line) < 300, len(line)


def test_one_line_escapes_and_bounds_any_message():
    from vecu.common.errors import excerpt
    from vecu.tools.cli.entry import MAX_MESSAGE_CHARS, one_line

    assert one_line("a\nb\x1b[2J") == "a\\nb\\x1b[2J"
    long = one_line("--x: " + "y" * 100_000 + "; fix it")
    assert len(long) <= MAX_MESSAGE_CHARS and long.startswith("--x: y") and long.endswith("fix it")
    assert excerpt("\x07" * 100, 11) == "\\x07\\x07..."
    assert excerpt("ab") == "ab" and len(excerpt("z" * 1000)) == 80


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "--params", "a\nb.toml"], "a\\nb.toml"),  # a path with a newline
        (["dump", LOG, "--filter", "x" * 100_000], "--filter"),  # a huge argument
        (["run", "--model", "m" * 100_000], "--model"),  # argparse's own message
        (["run", "--scenario", "\x1b[31mred"], "\\x1b[31mred"),  # a terminal's escape
    ],
)
def test_every_error_is_one_printable_line(vecu, argv, needle):
    rc, _, err = vecu(argv)
    assert rc == 2
    line = one_sentence(err, needle)
    assert line.isprintable() and len(line) <= MAX_MESSAGE_CHARS, len(line)


def test_a_path_with_a_newline_stays_on_one_line(vecu, tmp_path):
    """The DBC loader names the file as given (no repr): the boundary escapes it."""
    dbc = tmp_path / "my\ncar.dbc"
    dbc.write_text("BO_ oops\n")
    rc, _, err = vecu(["dump", LOG, "--dbc", dbc])
    assert rc == 2
    one_sentence(err, "my\\ncar.dbc", "cannot be parsed")


def _twice(tmp_path: Path) -> Path:
    """fixcar.dbc with its first message defined twice (and its broken message removed)."""
    text = (FIXCAR / "fixcar.dbc").read_text()
    first = text.index("BO_ ")
    second = text.index("BO_ ", first + 1)
    cut = text.index("BO_ ", text.index("HUD_DISPLAY") - 10)
    end = text.find("\nBO_ ", cut + 1)
    body = text[:cut] + (text[end + 1 :] if end > 0 else "")
    p = tmp_path / "twice.dbc"
    p.write_text(body[:second] + text[first:second] + body[second:])
    return p


def test_a_message_defined_twice_is_one_warning_line(tmp_path):
    """In a real process: cantools logs two lines per message defined twice; vecu one."""
    dbc = _twice(tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "vecu.tools.cli", "mapping", "suggest", "--dbc", str(dbc)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "Overwriting" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "defines WHEEL_SPEEDS (0x1A0) more than once" in lines[0], lines


def test_a_dbc_given_twice_is_read_once(vecu, caplog):
    dbc = ROOT / "dbc" / "vecu_inputs.dbc"
    rc, _, err = vecu(["dump", LOG, "--dbc", dbc, "--dbc", dbc, "--no-progress"])
    assert rc == 0, err
    assert not [r for r in caplog.records if r.levelname == "WARNING"], caplog.text


@pytest.mark.parametrize(
    ("rows", "needle"),
    [
        ("0,0\n0.1,0.5\n0.2,0.9\n0.3,1e308\n", "mu 1e+308 in data row 4 is beyond +-10"),
        ("0,0\n0.1,0.5\n0.2,-1e308\n0.4,1e308\n", "beyond +-10"),
        ("0,0\n1e-300,0.5\n2e-300,0.9\n", "spanning a range of slip"),
        ("0,0\n0.1,0.5\n1e300,0.9\n", "slip 1e+300"),
    ],
)
def test_a_tire_curve_out_of_range_is_one_sentence_without_warnings(capfd, tmp_path, rows,
                                                                    needle):  # fmt: skip
    """numpy's and scipy's RuntimeWarnings (overflow) and LAPACK's own lines (DLASCL) are
    not printed: the values are refused first (filterwarnings = error makes a warning fail)."""
    from vecu.tools.cli import main

    f = tmp_path / "curve.csv"
    f.write_text("slip,mu\n" + rows)
    assert main(["tirefit", "--csv", str(f)]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    one_sentence(err, "curve.csv", needle)


@pytest.mark.parametrize(
    ("content", "needle"),
    [(b'name = "d\xe9j\xe0"\n', "not UTF-8 text (byte 9)"), (b"\x89PNG\x00\x01", "binary file")],
)
def test_load_params_of_a_file_that_is_not_text_is_a_config_error(tmp_path, content, needle):
    p = tmp_path / "car.toml"
    p.write_bytes(content)
    with pytest.raises(ConfigError, match=r"car\.toml: not valid TOML") as info:
        load_params(str(p))
    assert needle in str(info.value)


def _run_folder(tmp_path: Path, vecu) -> Path:
    run = tmp_path / "run"
    rc, _, err = vecu(["run", "--duration", "0.2", "--no-report", "--no-progress", "--out", run])
    assert rc in (0, 1), err
    return run


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda t: t.replace("\n", "\n" + "9" * 200_000 + "\n", 1), "is not a CSV table"),
        (lambda t: t + "0," * 40_000 + "\xe9\n", "is not UTF-8 text"),  # past the first 64 kB
    ],
    ids=["a field of 200 kB", "latin-1 after 64 kB"],
)
def test_a_broken_estimates_table_is_one_sentence(vecu, tmp_path, edit, needle):
    run = _run_folder(tmp_path, vecu)
    csv = run / "estimates.csv"
    text = csv.read_text()
    csv.write_bytes(edit(text).encode("latin-1"))
    rc, _, err = vecu(["report", run, "--out", tmp_path / "rep", "--no-progress"])
    assert rc == 2
    one_sentence(err, "RUN", "estimates.csv", needle)


def test_a_cut_traffic_log_refused_by_report_is_one_sentence(vecu, tmp_path):
    """The report's warning of a cut log comes after the report: a refused one is the error."""
    run = _run_folder(tmp_path, vecu)
    log = run / "traffic.log"
    log.write_bytes(log.read_bytes()[:104])
    rc, _, err = vecu(["report", run, "--out", tmp_path / "rep", "--no-progress"])
    assert rc == 2
    one_sentence(err, "traffic.log")
