"""Bad DBC input: one clear ConfigError, never a traceback or a silent wrong value."""

from __future__ import annotations

import pytest

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.ecu.com.codec import Codec


def test_missing_required_message():
    with pytest.raises(ConfigError, match="lacks the required message WHEEL_SPEED_MIDDLE"):
        Codec.from_dbc(dbc.path(dbc.INPUTS), required={"WHEEL_SPEED_MIDDLE": ["X"]})


def test_missing_required_signal():
    with pytest.raises(ConfigError, match="lacks the required signal WS_XX"):
        Codec.from_dbc(dbc.path(dbc.INPUTS), required={"WHEEL_SPEED_FRONT": ["WS_FL", "WS_XX"]})


def test_unknown_names():
    c = Codec.from_dbc(dbc.path(dbc.INPUTS))
    with pytest.raises(ConfigError, match="not in the DBC"):
        c.message_index("NOPE")
    with pytest.raises(ConfigError, match="not in message WHEEL_SPEED_FRONT"):
        c.signal_slot("WHEEL_SPEED_FRONT", "WS_RR")


def test_broken_and_missing_files(tmp_path):
    bad = tmp_path / "broken.dbc"
    bad.write_text("BO_ twelve X: eight\n SG_ : : :\n")
    with pytest.raises(ConfigError, match="cannot be parsed"):
        Codec.from_dbc(bad)
    with pytest.raises(ConfigError, match="does not exist"):
        Codec.from_dbc(tmp_path / "nope.dbc")


def test_big_endian_signal_is_refused(tmp_path):
    p = tmp_path / "be.dbc"
    p.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: A\nBO_ 256 M: 8 A\n SG_ S : 7|16@0+ (1,0) [0|100] "" A\n'
        'BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;\nBA_ "GenMsgCycleTime" BO_ 256 10;\n'
    )
    with pytest.raises(ConfigError, match="big-endian"):
        Codec.from_dbc(p)


def test_missing_cycle_time_is_refused(tmp_path):
    p = tmp_path / "nocycle.dbc"
    p.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: A\nBO_ 256 M: 8 A\n SG_ S : 0|16@1+ (1,0) [0|100] "" A\n'
    )
    with pytest.raises(ConfigError, match="GenMsgCycleTime"):
        Codec.from_dbc(p)
    Codec.from_dbc(p, require_cycle_time=False)
