"""DBC files are parsed once per process (common.dbcfiles): the ECU's codecs and the plant's
encoders share one parse while the file is unchanged; a changed file is parsed again; a
broken one is one sentence and is not kept."""

from __future__ import annotations

import os

import cantools
import pytest

import dbc
from common import dbcfiles
from common.errors import ConfigError
from ecu.com.codec import Codec, load_database
from plant.contract import dbcfile


@pytest.fixture
def parses(monkeypatch):
    """The number of DBC files cantools parsed since the cache was emptied."""
    count = [0]
    real = cantools.database.can.Database.add_dbc_file

    def counting(self, *args, **kwargs):
        count[0] += 1
        return real(self, *args, **kwargs)

    monkeypatch.setattr(cantools.database.can.Database, "add_dbc_file", counting)
    dbcfiles.clear()
    yield count
    dbcfiles.clear()


def test_ecu_and_plant_share_one_parse(parses):
    p = dbc.path(dbc.INPUTS)
    a = load_database([p])
    Codec.from_dbc(p)
    b = dbcfile.load(p)
    assert parses[0] == 1 and a is b
    load_database([p, dbc.path(dbc.TRUTH)])  # another set of files: one database of both
    assert parses[0] == 3
    load_database([p, dbc.path(dbc.TRUTH)])
    assert parses[0] == 3


def test_a_changed_file_is_parsed_again(parses, tmp_path):
    src = dbc.path(dbc.INPUTS).read_text()
    p = tmp_path / "inputs.dbc"
    p.write_text(src)
    before = load_database([p])
    changed = src.replace("WHEEL_SPEED_FRONT", "WHEEL_SPEED_FRONX")
    assert changed != src and len(changed) == len(src)
    p.write_text(changed)
    st = p.stat()
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # same size, newer
    after = load_database([p])
    assert parses[0] == 2 and after is not before
    assert "WHEEL_SPEED_FRONX" in [m.name for m in after.messages]


def test_a_broken_file_is_one_sentence_and_not_kept(parses, tmp_path):
    p = tmp_path / "broken.dbc"
    p.write_text("BO_ 1 X: 8 Y\n SG_ this is not a signal\n")
    with pytest.raises(ConfigError, match="cannot be parsed"):
        load_database([p])
    with pytest.raises(ConfigError, match="does not exist"):
        dbcfile.load(tmp_path / "missing.dbc")
    p.write_text(dbc.path(dbc.INPUTS).read_text())
    assert len(load_database([p]).messages) == len(load_database([dbc.path(dbc.INPUTS)]).messages)
