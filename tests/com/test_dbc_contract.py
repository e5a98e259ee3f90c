"""Every shipped DBC parses and follows the contract's hygiene (SPEC section 2)."""

from __future__ import annotations

import cantools
import pytest

from vecu import dbc
from vecu.ecu.com.codec import Codec

ALL = dbc.all_paths()


def test_three_files_shipped():
    assert {p.name for p in ALL} == {dbc.INPUTS, dbc.OUTPUTS, dbc.TRUTH}


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_parses_and_is_hygienic(path):
    db = cantools.database.load_file(str(path))
    assert db.messages
    for m in db.messages:
        assert not m.is_extended_frame and m.frame_id <= 0x7FF
        assert m.length == 8
        assert m.cycle_time == 10, m.name
        assert m.comment, m.name
        names = [s.name for s in m.signals]
        assert names[:2] == ["CRC", "COUNTER"], m.name
        for s in m.signals:
            assert s.byte_order == "little_endian"
            assert s.comment, f"{m.name}.{s.name} has no CM_ comment"
            assert s.minimum is not None and s.maximum is not None
            # every signal documents its invalid value, or that it has none
            has_inv = "InvalidRaw" in s.dbc.attributes
            assert ("Invalid: raw" in s.comment) == has_inv, f"{m.name}.{s.name}"
            assert has_inv or "No invalid value" in s.comment, f"{m.name}.{s.name}"
            if s.name[:3] in (
                "WS_",
                "AX",
                "AY",
                "YAW",
                "SWA",
                "T_",
                "FX_",
                "FY_",
                "FZ_",
                "VX",
                "VY",
            ):
                # status codes and flags (1 bit, or a value table of codes) are exempt
                codes = s.length == 1 or (
                    s.choices and "INVALID" not in {str(v) for v in s.choices.values()}
                )
                assert has_inv or s.name.endswith("QUALITY") or codes, (
                    f"{m.name}.{s.name} needs one"
                )
    Codec(db)  # the fast codec accepts every shipped message


def test_resolutions_meet_spec(dbc_paths):
    db = cantools.database.load_file(str(dbc_paths["inputs"]))
    lsb = {(m.name, s.name): s.scale for m in db.messages for s in m.signals}
    assert lsb[("WHEEL_SPEED_FRONT", "WS_FL")] <= 0.01
    assert lsb[("IMU_ACCEL_YAW", "AX")] <= 0.01 and lsb[("IMU_ACCEL_YAW", "AY")] <= 0.01
    assert lsb[("IMU_ACCEL_YAW", "YAW_RATE")] <= 0.0002
    assert lsb[("STEERING_ANGLE", "SWA")] <= 0.1 * 3.141592653589793 / 180
    out = cantools.database.load_file(str(dbc_paths["outputs"]))
    for m in out.messages:
        for s in m.signals:
            if s.name.startswith("T_"):
                assert s.scale <= 2
            if s.name[:3] in ("FX_", "FY_", "FZ_"):
                assert s.scale <= 5


def test_ids_do_not_collide(dbc_paths):
    ids = [
        m.frame_id for p in dbc_paths.values() for m in cantools.database.load_file(str(p)).messages
    ]
    assert len(ids) == len(set(ids))


def test_layout_table_is_current():
    from vecu.tools.cli.commands.dbc_doc import render_layout

    committed = (dbc.path(dbc.INPUTS).parent / "LAYOUT.md").read_text()
    assert committed == render_layout(ALL), "dbc/LAYOUT.md is stale: run `vecu dbc-doc`"
