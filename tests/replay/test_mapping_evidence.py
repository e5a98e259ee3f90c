"""`vecu mapping check` never passes unchecked (issue 22, part 4).

- A wrong sign is found on small motion when the sensors' noise allows it: 10 s of the
  Subaru log (55-65 s, nearly straight at 20-25 m/s) where r V moves 0.06 m/s^2 rms (the
  old fixed 0.3 m/s^2 threshold left ay unchecked there): ay correlates +0.72 with r V over
  27 independent samples (z = 4.4), so a flipped ay, or a flipped steering, is WRONG.
- A reference's scale on top of its DBC unit is named: at load (a warning) and by the check
  (it reads 1/3.6 times the wheel speeds; the line and "remove scale").
- A log without turns leaves yaw rate, ay and steering "not checked", with what to drive,
  exit 3 and no "all checks pass"; that line comes only when every check ran and passed.
"""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import cantools
import numpy as np
import pytest

from vecu.tools.cli import main
from vecu.tools.cli.commands.mapping import verdict
from vecu.tools.mapping.check import Finding
from vecu.tools.mapping.evidence import relate
from vecu.tools.mapping.file import MAPPINGS_DIR

SUBARU = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"


def _check(capsys, log, dbc, mapping) -> tuple[int, str]:
    rc = main(["mapping", "check", str(log), "--dbc", str(dbc), "--mapping", str(mapping)])
    cap = capsys.readouterr()
    return rc, cap.out + cap.err


def _tags(out: str) -> dict[str, str]:
    """input -> ok / WRONG / - from the check lines."""
    tags = {}
    for x in out.splitlines():
        parts = x.split()
        if len(parts) > 2 and parts[0] in ("ok", "WRONG", "-") and parts[1].endswith(":"):
            tags[parts[1][:-1]] = parts[0]
    return tags


@pytest.fixture(scope="module")
def subaru_cruise(tmp_path_factory) -> Path:
    """The Subaru log from 55 s to 65 s: small steering corrections at 20-25 m/s."""
    path = tmp_path_factory.mktemp("subaru-cruise") / "cruise.log"
    with gzip.open(SUBARU / "can_sample.log.gz", "rt") as src:
        lines = src.read().splitlines()
    t0 = float(lines[0][1:].split(")")[0])
    keep = [x for x in lines if 55.0 <= float(x[1:].split(")")[0]) - t0 < 65.0]
    path.write_text("\n".join(keep) + "\n")
    return path


def _subaru_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = (MAPPINGS_DIR / "subaru_motec.toml").read_text()
    assert old in text, old
    p = tmp_path / "variant.toml"
    p.write_text(text.replace(old, new))
    return p


def test_cruise_checks_ay_and_steering_on_small_motion(capsys, subaru_cruise):
    _rc, out = _check(capsys, subaru_cruise, SUBARU / "sample_can_spec.dbc", "subaru_motec")
    tags = _tags(out)
    assert tags["ay"] == "ok" and tags["swa"] == "ok", out
    assert "WRONG" not in tags.values(), out
    ay = next(x for x in out.splitlines() if x.split()[1:2] == ["ay:"])
    assert "c = +0.72" in ay, ay


def test_cruise_finds_ay_inverted(capsys, subaru_cruise, tmp_path):
    flipped = _subaru_variant(tmp_path, 'signal = "ACCEL_LAT", unit = "m/s^2" }',
                              'signal = "ACCEL_LAT", unit = "m/s^2", sign = -1 }')  # fmt: skip
    rc, out = _check(capsys, subaru_cruise, SUBARU / "sample_can_spec.dbc", flipped)
    assert rc == 1, out
    assert _tags(out)["ay"] == "WRONG", out
    assert "ay: is inverted against yaw rate x speed (c = -0.72" in out
    assert "-> set sign = 1" in out and "all checks pass" not in out


def test_cruise_finds_steering_inverted(capsys, subaru_cruise, tmp_path):
    flipped = _subaru_variant(tmp_path, 'unit = "deg", sign = -1 }', 'unit = "deg" }')
    rc, out = _check(capsys, subaru_cruise, SUBARU / "sample_can_spec.dbc", flipped)
    assert rc == 1, out
    assert _tags(out)["swa"] == "WRONG", out
    assert "swa: is inverted against yaw rate / speed" in out
    assert "-> set sign = -1" in out


def test_reference_scale_on_its_unit_is_named(capsys, fixcar):
    old = 'signal = "SPEED" }'
    variant = fixcar.mapping_with(old, 'signal = "SPEED", scale = 0.2778 }')
    rc, out = _check(capsys, fixcar.log, fixcar.dbc, variant)
    line = next(
        i for i, x in enumerate(variant.read_text().splitlines(), 1) if x.startswith("speed =")
    )
    assert f"warning: variant.toml:{line}: reference.speed has scale = 0.2778, a km/h -> m/s" in out
    assert "applies twice" in out
    assert rc == 1, out
    assert _tags(out)["reference.speed"] == "WRONG", out
    assert "reads 0.2778 times the wheel speeds (a km/h factor applied twice" in out
    assert f"change variant.toml:{line}: speed = " in out
    assert "-> remove scale = 0.2778" in out


def test_reference_off_by_a_unit_without_scale_is_named(capsys, fixcar):
    new = 'signal = "SPEED", unit = "m/s", ignore_dbc_unit = true }'
    variant = fixcar.mapping_with('signal = "SPEED" }', new)
    rc, out = _check(capsys, fixcar.log, fixcar.dbc, variant)
    assert rc == 1 and _tags(out)["reference.speed"] == "WRONG", out
    assert "(km/h read as m/s)" in out and "-> set scale = 0.277" in out
    assert "warning:" not in out.replace("warning: the DBC fixcar.dbc", "")


def _straight_log(fixcar, seconds: float = 8.0) -> Path:
    """The fixcar's bus on a straight road: speed changes, no turn (sensors with noise)."""
    db = cantools.database.load_file(fixcar.dbc, strict=False)
    enc = {m.name: m for m in db.messages}
    rng = np.random.default_rng(3)
    lines = []
    for i in range(int(seconds * 100)):
        t = 1700000000.0 + i * 0.01
        v = 15.0 + 2.0 * math.sin(2 * math.pi * 0.25 * i * 0.01)
        ax = 2.0 * 2 * math.pi * 0.25 * math.cos(2 * math.pi * 0.25 * i * 0.01)
        ws = {w: round(max(0.0, (v + rng.normal(0, 0.02)) * 3.6), 2)
              for w in ("WHL_FL", "WHL_FR", "WHL_RL", "WHL_RR")}  # fmt: skip
        frames = [
            (0x1A0, enc["WHEEL_SPEEDS"].encode(ws)),
            (0x1B0, enc["CHASSIS"].encode({
                "YAW_RATE": round(rng.normal(0, 0.1), 2),
                "LAT_ACCEL": round(rng.normal(0, 0.05), 3),
                "LONG_ACCEL": round(ax + rng.normal(0, 0.05), 3), "CHASSIS_COUNTER": i % 256})),
            (0x1C0, enc["STEERING"].encode({
                "STEER_ANGLE": 0.0, "STEER_FRACTION": round(rng.normal(0, 0.2), 1),
                "STEER_RATE": 0})),
        ]  # fmt: skip
        lines += [f"({t + 0.001 * (j + 1):.6f}) can0 {fid:03X}#{data.hex().upper()}"
                  for j, (fid, data) in enumerate(frames)]  # fmt: skip
    return fixcar.log_with(lines, "straight.log")


def test_straight_drive_leaves_turn_checks_not_checked(capsys, fixcar):
    rc, out = _check(capsys, _straight_log(fixcar), fixcar.dbc, fixcar.mapping)
    tags = _tags(out)
    assert [n for n, tag in tags.items() if tag == "-"] == ["yaw_rate", "ay", "swa",
                                                              "reference.speed"], out  # fmt: skip
    assert tags["ax"] == "ok" and all(tags[w] == "ok" for w in ("ws_fl", "ws_rr")), out
    assert "yaw_rate: not checked: too little evidence from" in out
    assert "drive a few turns above 5 m/s" in out
    assert "all checks pass" not in out
    assert out.rstrip().endswith(
        "5 checks pass, 4 not checked (yaw_rate, ay, swa, reference.speed): the log lacks turns "
        "and VEHICLE_SPEED frames; drive what the lines above say and check again"
    ), out
    assert rc == 3


def test_straight_drive_with_a_wrong_sign_still_fails(capsys, fixcar):
    variant = fixcar.mapping_with('signal = "LONG_ACCEL" }', 'signal = "LONG_ACCEL", sign = -1 }')
    rc, out = _check(capsys, _straight_log(fixcar), fixcar.dbc, variant)
    assert rc == 1 and _tags(out)["ax"] == "WRONG", out
    assert "1 check(s) failed (ax): fix the mapping lines above; 4 not checked" in out


def test_all_checks_pass_only_when_every_check_ran():
    ran = [Finding("ax", True, "follows"), Finding("ay", True, "follows")]
    assert verdict(ran, []) == "all checks pass"
    assert verdict([*ran, Finding("swa", None, "x", lacks="turns")], []) == (
        "2 checks pass, 1 not checked (swa): the log lacks turns; drive what the lines above "
        "say and check again"
    )


def test_a_chance_correlation_of_slow_drifts_is_not_evidence():
    """Two independent random walks over 3 s correlate at c = -0.86 (seed 1) by chance:
    with under 5 independent samples that is no sign (z = 1.6 < 3)."""
    rng = np.random.default_rng(1)
    x, y = np.cumsum(rng.normal(0, 1, 300)), np.cumsum(rng.normal(0, 1, 300))
    rel = relate(x, y, np.ones(300, bool))
    assert rel.c < -0.8 and rel.n_eff < 6
    assert not rel.judged and not rel.refutes
    # the same relation, really there, over 30 s: judged
    t = np.arange(3000) * 0.01
    x = np.sin(2 * np.pi * 0.2 * t) + rng.normal(0, 0.5, t.size)
    rel = relate(x, -x + rng.normal(0, 0.5, t.size), np.ones(t.size, bool))
    assert rel.judged and rel.c < -0.8
