"""Every reader of a user's file through one boundary (issue 23, "one boundary for user
input"): a DBC given to any command (``tools.cli.fileio.check_dbc`` / ``require_messages``, in
``tools.mapping.dbcload.load_foreign_dbc`` for another car's DBC) and the plant's TOML
readers (``common.tomlread.read_toml_file``: the plant does not import ``tools``) give one
sentence naming the file for a missing file, a folder, a binary file, text that is not
UTF-8, and a file that is not what the option reads."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import DATA, LOG, digest, one_sentence

from vecu.common.errors import ConfigError

MAPPING = DATA / "replay" / "fixcar.toml"
DBC_KINDS = {  # kind -> what the sentence says
    "missing": "does not exist",
    "folder": "is a folder",
    "binary": "is a binary file",
    "latin1": "is not UTF-8",
    "empty": "defines no messages",
}


def _dbc(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / f"{kind}.dbc"
    if kind == "folder":
        p.mkdir()
    elif kind == "binary":
        p.write_bytes(b"\x00\x01\x02\xff\xfeBO_ 1 X: 8 Y\n")
    elif kind == "latin1":
        p.write_bytes('VERSION "d\xe9j\xe0 vu"\n'.encode("latin-1"))
    elif kind == "empty":  # parses as a database without any message: not the car's DBC
        p.write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_:\n')
    return p


def _dbc_argv(cmd: str, dbc: Path, tmp_path: Path) -> list:
    return {
        "mapping suggest": ["mapping", "suggest", "--dbc", dbc],
        "mapping suggest --out": ["mapping", "suggest", "--dbc", dbc, "--out",
                                  tmp_path / "draft.toml"],
        "mapping check": ["mapping", "check", LOG, "--dbc", dbc, "--mapping", MAPPING],
        "replay": ["replay", LOG, "--dbc", dbc, "--mapping", MAPPING, "--out", tmp_path / "r"],
        "dbc-doc": ["dbc-doc", "--stdout", dbc],
    }[cmd]  # fmt: skip


@pytest.mark.parametrize("kind", list(DBC_KINDS))
@pytest.mark.parametrize(
    "cmd", ["mapping suggest", "mapping suggest --out", "mapping check", "replay", "dbc-doc"]
)
def test_a_bad_dbc_is_one_sentence(vecu, tmp_path, cmd, kind):
    dbc = _dbc(tmp_path, kind)
    before = digest(dbc) if dbc.is_file() else None
    rc, out, err = vecu(_dbc_argv(cmd, dbc, tmp_path))
    assert rc == 2, err
    one_sentence(err, "DBC" if cmd == "dbc-doc" else "--dbc", dbc.name, DBC_KINDS[kind])
    assert "\\x00" not in err and "\x00" not in err  # no raw bytes of the file quoted
    assert "wrote" not in out and not (tmp_path / "draft.toml").exists()
    if before is not None:
        assert digest(dbc) == before


# --- the plant's TOML readers --------------------------------------------------------------


def _bad_toml(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / "bad" / "vehicle9.toml"
    p.parent.mkdir(exist_ok=True)
    if kind == "folder":
        p.mkdir()
    elif kind == "binary":
        p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    elif kind == "latin1":
        p.write_bytes('name = "d\xe9j\xe0 vu"\n'.encode("latin-1"))
    elif kind == "nested":
        p.write_text("a = " + "[" * 50_000 + "]" * 50_000 + "\n")
    elif kind == "nul":  # valid UTF-8, but a NUL byte: a binary file
        p.write_bytes(b'name = "x"\n\x00\n')
    return p


def _read_scenario(p: Path) -> None:
    from vecu.plant import scenarios

    scenarios.load_file(p)


def _read_sensors(p: Path) -> None:
    from vecu.plant.sensors import load_toml

    load_toml(p)


def _read_vehicle(module: str, func: str):
    def read(p: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        import importlib

        mod = importlib.import_module(module)
        monkeypatch.setattr(mod, "PARAMS_DIR", p.parent)
        getattr(mod, func)(9)

    return read


READERS = {
    "scenario": lambda p, _mp: _read_scenario(p),
    "sensors": lambda p, _mp: _read_sensors(p),
    "twotrack vehicle": _read_vehicle("vecu.plant.models.twotrack_params", "load_twotrack_params"),
    "plant vehicle": _read_vehicle("vecu.plant.actuators", "load_plant_params"),
}
TOML_KINDS = {  # kind -> what the sentence says
    "folder": "folder",
    "binary": "binary",
    "latin1": "not UTF-8",
    "nested": "nested too deep",
    "nul": "binary",
}


@pytest.mark.parametrize("kind", list(TOML_KINDS))
@pytest.mark.parametrize("reader", list(READERS))
def test_the_plant_reads_toml_files_through_one_boundary(tmp_path, monkeypatch, reader, kind):
    p = _bad_toml(tmp_path, kind)
    if kind == "folder" and "vehicle" in reader:
        pytest.skip("a vehicle file is found by is_file(): a folder is a missing vehicle")
    with pytest.raises(ConfigError) as info:
        READERS[reader](p, monkeypatch)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400, msg
    assert str(p) in msg and TOML_KINDS[kind] in msg, msg
