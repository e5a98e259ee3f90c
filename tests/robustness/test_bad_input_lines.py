"""Bad input a user gives (issue 23, part B): one sentence on stderr and exit 2, never a
traceback; the durations, the shared file readers and the output checks are the boundaries."""

from __future__ import annotations

import os
import shutil
import sys
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import DATA, one_sentence
from test_bad_outputs import _unshare_ro, read_only_works  # noqa: F401 (a fixture)

FIXCAR = DATA / "replay"
OWN_LOG = DATA / "inspect" / "frames.log"


@pytest.fixture
def files(tmp_path) -> dict[str, Path]:
    """Files a user may give by mistake, and the fixcar files beside them."""
    f = {name: tmp_path / name for name in ("fixcar.log", "fixcar.dbc", "fixcar.toml")}
    for name, p in f.items():
        shutil.copy(FIXCAR / name, p)
    f["latin"] = tmp_path / "latin.toml"
    f["latin"].write_bytes('name = "d\xe9j\xe0 vu"\n'.encode("latin-1"))
    f["binary"] = tmp_path / "binary.toml"
    f["binary"].write_bytes(bytes(range(256)) * 4)
    f["scale0"] = tmp_path / "scale0.toml"
    text = f["fixcar.toml"].read_text()
    old = 'signal = "WHL_FL" }'
    assert old in text
    f["scale0"].write_text(text.replace(old, 'signal = "WHL_FL", scale = 0 }'))
    f["no_md.fmu"] = tmp_path / "no_md.fmu"
    with zipfile.ZipFile(f["no_md.fmu"], "w") as z:
        z.writestr("readme.txt", "not an FMU")
    f["a_file"] = tmp_path / "a_file"
    f["a_file"].write_text("keep\n")
    f["deep"] = tmp_path / "deep.toml"  # 100 000 levels: Python's RecursionError in tomllib
    f["deep"].write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    return f


FOREIGN = ["replay", "fixcar.log", "--dbc", "fixcar.dbc"]
CHECK = ["mapping", "check", "fixcar.log", "--dbc", "fixcar.dbc"]
# (command line: words naming a key of ``files`` are replaced by its path), needle
CASES = {
    "run --duration 1e300": (["run", "--duration", "1e300"], "--duration"),
    "run --duration 0.005": (["run", "--duration", "0.005"], "--duration"),
    "run --duration 1e-9": (["run", "--duration", "1e-9"], "--duration"),
    "plant --duration 1e300": (["plant", "--duration", "1e300"], "--duration"),
    "plant --lockstep --duration 1e300": (["plant", "--lockstep", "--duration", "1e300"],
                                          "--duration"),
    "replay own --params latin-1": (["replay", OWN_LOG, "--params", "latin"], "not UTF-8"),
    "replay --params latin-1": ([*FOREIGN, "--mapping", "fixcar.toml", "--params", "latin"],
                                "not UTF-8"),
    "replay --params binary": ([*FOREIGN, "--mapping", "fixcar.toml", "--params", "binary"],
                               "binary file"),
    "replay --mapping latin-1": ([*FOREIGN, "--mapping", "latin"], "not UTF-8"),
    "replay --out a file": ([*FOREIGN, "--mapping", "fixcar.toml", "--out", "a_file"],
                            "is a file, not a folder"),
    "mapping check --params latin-1": ([*CHECK, "--mapping", "fixcar.toml", "--params", "latin"],
                                       "not UTF-8"),
    "mapping check --mapping latin-1": ([*CHECK, "--mapping", "latin"], "not UTF-8"),
    "mapping check scale = 0": ([*CHECK, "--mapping", "scale0"], "scale = 0"),
    "fmu doc zip without a model description": (["fmu", "doc", "no_md.fmu"], "is not an FMU"),
    "fmu doc binary": (["fmu", "doc", "binary"], "not a zip archive"),
    "identify --base binary": (["identify", "--log", "fixcar.log", "--base", "binary", "-o",
                                "out.toml"], "binary file"),
    "identify --base latin-1": (["identify", "--log", "fixcar.log", "--base", "latin", "-o",
                                 "out.toml"], "not UTF-8"),
    "identify --seed -1": (["identify", "--vehicle", "1", "--seed", "-1", "-o", "out.toml"],
                           "--seed"),
    # a TOML file nested 100 000 levels deep (3000 lines of RecursionError before)
    "run --params deep": (["run", "--params", "deep", "--duration", "0.1"], "nested too deep"),
    "run --scenario deep": (["run", "--scenario", "deep", "--duration", "0.1"],
                            "nested too deep"),
    "plant --sensors deep": (["plant", "--sensors", "deep", "--duration", "0.1"],
                             "nested too deep"),
    "replay --mapping deep": ([*FOREIGN, "--mapping", "deep"], "nested too deep"),
    "campaign deep": (["campaign", "deep"], "nested too deep"),
    "hil-check --tolerances deep": (["hil-check", "--tolerances", "deep"], "nested too deep"),
    "identify --sheet deep": (["identify", "--drive", "fixcar.log", "--sheet", "deep", "-o",
                               "out.toml"], "nested too deep"),
}  # fmt: skip


def _argv(words: list, files: dict[str, Path], tmp_path: Path) -> list[str]:
    out = []
    for w in words:
        w = str(w)
        out.append(str(files[w]) if w in files else str(tmp_path / w) if w == "out.toml" else w)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_sentence(vecu, files, tmp_path, case):
    words, needle = CASES[case]
    rc, _, err = vecu(_argv(words, files, tmp_path))
    assert rc == 2, err
    one_sentence(err, needle)
    assert files["a_file"].read_text() == "keep\n"


RO_CASES = {
    "replay --out": ([*FOREIGN, "--mapping", "fixcar.toml", "--out", "RO/out"], "--out"),
    "mapping suggest --out": (["mapping", "suggest", "--dbc", "fixcar.dbc", "--out",
                               "RO/m.toml"], "--out"),
    "identify -o": (["identify", "--vehicle", "1", "--duration", "1", "-o", "RO/id.toml"],
                    "-o"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(RO_CASES))
def test_read_only_output_is_one_sentence(files, tmp_path, read_only_works, case):  # noqa: F811
    words, option = RO_CASES[case]
    ro = tmp_path / "ro"
    ro.mkdir()
    argv = [w.replace("RO", str(ro)) for w in _argv(words, files, tmp_path)]
    res = _unshare_ro(ro, argv)
    assert res.returncode == 2, res.stderr
    one_sentence(res.stderr, option, "read-only file system")
    assert list(ro.iterdir()) == []
