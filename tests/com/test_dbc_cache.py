"""DBC files are parsed once per process (common.dbcfiles): the ECU's codecs and the plant's
encoders share one parse while the file is unchanged, each with a database of its own; a
changed file is parsed again; a broken one is one sentence and is not kept."""

from __future__ import annotations

import os

import cantools
import pytest

from vecu import dbc
from vecu.common import dbcfiles
from vecu.common.errors import ConfigError
from vecu.ecu.com.codec import Codec, load_database
from vecu.plant.contract import dbcfile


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


def _layout(db) -> list:
    return [(m.name, m.frame_id, m.length, m.cycle_time,
             [(g.name, g.start, g.length, g.byte_order, g.is_signed, g.scale, g.offset,
               g.minimum, g.maximum, g.unit) for g in m.signals])
            for m in db.messages]  # fmt: skip


def test_ecu_and_plant_share_one_parse(parses):
    p = dbc.path(dbc.INPUTS)
    a = load_database([p])
    Codec.from_dbc(p)
    b = dbcfile.load(p)
    assert parses[0] == 1
    assert a is not b and dbcfile.load(p) is not b  # each its own: a change stays there
    assert _layout(a) == _layout(b) == _layout(cantools.database.load_file(str(p)))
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


def test_uncached_parses_afresh_and_keeps_nothing(parses):
    """What the FMU's slave builds its codecs with (nothing made inside an FMU outlives it)."""
    p, q = dbc.path(dbc.OUTPUTS), dbc.path(dbc.TRUTH)
    load_database([p])  # kept
    with dbcfiles.uncached():
        load_database([p])  # parsed again all the same
        Codec.from_dbc(q, require_cycle_time=False)
    assert parses[0] == 3 and len(dbcfiles._cache) == 1  # q was not kept
    load_database([q])
    load_database([q])
    assert parses[0] == 4 and len(dbcfiles._cache) == 2
