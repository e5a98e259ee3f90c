"""`vecu mapping check` finds wrong signs and scales on a log; `suggest` drafts a mapping.

Done-when of the brief: on the Subaru log, `check` finds the known ACCEL_LONG inversion and
the right-positive steering when the mapping's signs are removed, and passes with the shipped
mapping.
"""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import pytest

from vecu.tools.cli import main
from vecu.tools.mapping.dbcload import load_foreign_dbc
from vecu.tools.mapping.file import MAPPINGS_DIR, load_mapping

SUBARU = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"


@pytest.fixture(scope="module")
def subaru_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("subaru-check") / "can_sample.log"
    with gzip.open(SUBARU / "can_sample.log.gz", "rb") as src, path.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    return path


def _check(capsys, log, dbc, mapping) -> tuple[int, str]:
    rc = main(["mapping", "check", str(log), "--dbc", str(dbc), "--mapping", str(mapping)])
    cap = capsys.readouterr()
    return rc, cap.out + cap.err


def _wrong(out: str) -> list[str]:
    return [x.split(":")[0].split()[-1] for x in out.splitlines() if x.strip().startswith("WRONG")]


def test_subaru_shipped_mapping_passes(capsys, subaru_log):
    rc, out = _check(capsys, subaru_log, SUBARU / "sample_can_spec.dbc", "subaru_motec")
    assert rc == 0, out
    assert "all checks pass" in out and not _wrong(out)


def test_subaru_without_signs_finds_ax_and_steering(capsys, subaru_log, tmp_path):
    text = (MAPPINGS_DIR / "subaru_motec.toml").read_text()
    nosign = tmp_path / "nosign.toml"
    nosign.write_text(text.replace(", sign = -1", ""))
    rc, out = _check(capsys, subaru_log, SUBARU / "sample_can_spec.dbc", nosign)
    assert rc == 1
    assert _wrong(out) == ["ax", "swa"]
    assert "ax: is inverted against dv/dt of the wheel speeds" in out
    assert "swa: is inverted against yaw rate / speed" in out
    lines = nosign.read_text().splitlines()
    ax_line = next(i for i, x in enumerate(lines, 1) if x.startswith("ax ="))
    assert f"change nosign.toml:{ax_line}: ax = " in out
    assert out.count("-> set sign = -1") == 2


def test_fixcar_passes_and_each_planted_mistake_is_found(capsys, fixcar):
    rc, out = _check(capsys, fixcar.log, fixcar.dbc, fixcar.mapping)
    assert rc == 0 and not _wrong(out), out
    cases = [
        ('signal = "YAW_RATE", sign = -1', 'signal = "YAW_RATE"', ["yaw_rate"], "set sign = -1"),
        ('signal = "WHL_FR" }', 'signal = "WHL_FR", unit = "m/s", ignore_dbc_unit = true }',
         ["ws_fr"], "km/h against m/s"),
        ('signal = "LAT_ACCEL" }', 'signal = "LAT_ACCEL", unit = "g", ignore_dbc_unit = true }',
         ["ay"], 'it is in m/s^2, not g: set unit = "m/s^2"'),
        ('signal = "YAW_RATE", sign = -1', 'signal = "YAW_RATE", sign = -1, unit = "rad/s", '
         "ignore_dbc_unit = true", ["yaw_rate"], 'set unit = "deg/s"'),
        ('signal = "LONG_ACCEL" }', 'signal = "CHASSIS_COUNTER", unit = "m/s^2" }', ["ax"],
         "is it the right signal?"),
    ]  # fmt: skip
    for old, new, wrong, needle in cases:
        rc, out = _check(capsys, fixcar.log, fixcar.dbc, fixcar.mapping_with(old, new))
        assert rc == 1, (old, out)
        assert _wrong(out) == wrong, (old, out)
        assert needle in out, (old, out)


def test_suggest_drafts_a_mapping_that_check_then_corrects(capsys, fixcar):
    draft = fixcar.tmp / "draft.toml"
    assert main(["mapping", "suggest", "--dbc", str(fixcar.dbc), "--out", str(draft)]) == 0
    text = draft.read_text()
    assert 'swa = { message = "STEERING", signals = ["STEER_ANGLE", "STEER_FRACTION"] }' in text
    # nothing points at another car's calibration: no active params line, a sheet to fill
    assert "cr_vehicle" not in text and not any(x.startswith("params") for x in text.splitlines())
    assert "mass =" in (fixcar.tmp / "draft.sheet.toml").read_text()
    # until the car's vehicle file exists, check and replay take --params (here the fixture's)
    text = text.replace("# params =", 'params = "cr_vehicle2"  # was: #')
    draft.write_text(text)
    m = load_mapping(draft, load_foreign_dbc(fixcar.dbc))
    assert m.inputs["ws_rr"].signals == ("WHL_RR",) and m.inputs["ax"].signals == ("LONG_ACCEL",)
    # signs cannot come from names: the check tells the one this car needs
    draft.write_text(text.replace(
        "[inputs]", 'channel = "can0"\n\n[inputs]'))  # fmt: skip
    rc, out = _check(capsys, fixcar.log, fixcar.dbc, draft)
    assert rc == 1 and _wrong(out) == ["yaw_rate"]


def test_mapping_without_action_is_one_sentence(capsys):
    assert main(["mapping"]) == 2
    assert "give an action" in capsys.readouterr().err
