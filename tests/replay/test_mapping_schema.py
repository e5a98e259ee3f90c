"""The mapping is validated like the parameter files; each silent mistake is now one sentence.

All on the fixcar fixture (tests/data/replay/make_fixture.py): big-endian signals, wheel
speeds in km/h, a two-part steering angle, two buses, a broken unrelated message.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from vecu.common.errors import ConfigError
from vecu.tools.mapping.dbcload import load_foreign_dbc
from vecu.tools.mapping.file import load_mapping


def _load(fixcar, path=None, params=None):
    return load_mapping(path or fixcar.mapping, load_foreign_dbc(fixcar.dbc), params=params)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        # a typo in a key was ignored: now the nearest valid key is named
        ('signal = "YAW_RATE", sign = -1', 'signal = "YAW_RATE", sing = -1',
         "unknown key 'sing' in inputs.yaw_rate; did you mean 'sign'?"),
        ('channel = "can0"', 'chanel = "can0"', "unknown key 'chanel' in the mapping's top "
         "level; did you mean 'channel'?"),
        # a km/h wheel speed declared rad/s was accepted although the DBC says km/h
        ('signal = "WHL_FL" }', 'signal = "WHL_FL", unit = "rad/s" }',
         "inputs.ws_fl declares unit 'rad/s' but the DBC gives WHL_FL of WHEEL_SPEEDS in 'km/h'"),
        # a reference's unit is checked as well (and used: see the replay test)
        ('signal = "SPEED" }', 'signal = "SPEED", unit = "m/s" }',
         "reference.speed declares unit 'm/s' but the DBC gives SPEED"),
        ('signal = "SPEED" }', 'signal = "SPEED", unit = "furlong" }',
         "reference.speed.unit 'furlong' is not one of"),
        ('sign = -1', 'sign = "-1"', "inputs.yaw_rate.sign must be a number, got '-1'"),
        ('signals = ["STEER_ANGLE", "STEER_FRACTION"]', 'signals = ["STEER_ANGLE", "STEER_FRAC"]',
         "names signal 'STEER_FRAC', which message STEERING lacks; did you mean 'STEER_FRACTION'?"),
        ('signals = ["STEER_ANGLE", "STEER_FRACTION"]', 'signals = ["STEER_ANGLE", "STEER_RATE"]',
         "sums signals of STEERING in different units (deg, deg/s)"),
        ('"CHASSIS", signal = "LAT_ACCEL"', '"HUD_DISPLAY", signal = "HUD_TEMP"',
         "message HUD_DISPLAY, which the mapping reads, is broken in the DBC (The signals"),
        ('signal = "LAT_ACCEL"', 'signal = "CHASSIS_COUNTER"',
         "inputs.ay needs unit = one of m/s^2, g: the DBC gives CHASSIS_COUNTER no unit"),
        ('signal = "LONG_ACCEL" }', 'signal = "LONG_ACCEL", unit = "deg" }',
         "inputs.ax.unit 'deg' is not one of m/s^2, g for this input"),
        ('message = "CHASSIS", signal = "LAT_ACCEL"', 'message = "CHASIS", signal = "LAT_ACCEL"',
         "names message 'CHASIS', which the DBC lacks; did you mean 'CHASSIS'?"),
        ("yaw_rate = {", "yaw_rat = {", "unknown input 'yaw_rat'; did you mean 'yaw_rate'?"),
    ],
)  # fmt: skip
def test_mistakes_are_one_sentence_exit_2(fixcar, capsys, old, new, needle):
    bad = fixcar.mapping_with(old, new)
    rc, _out, err = fixcar.replay(capsys, mapping=bad)
    assert rc == 2
    assert needle in fixcar.one_sentence(err)
    assert not (fixcar.tmp / "out").exists()


def test_sum_of_signals_offset_and_units_from_the_dbc(fixcar):
    m = _load(fixcar)
    swa = m.inputs["swa"]
    assert swa.signals == ("STEER_ANGLE", "STEER_FRACTION") and swa.unit == "deg"
    assert swa.convert(90.0) == pytest.approx(math.pi / 2)  # deg (the DBC's) -> rad
    r = m.params.rolling_radius[0]
    assert m.inputs["ws_fl"].convert(36.0) == pytest.approx(10.0 / r)  # km/h -> rad/s
    assert m.inputs["yaw_rate"].convert(10.0) == pytest.approx(-math.radians(10.0))
    assert m.reference["speed"].convert(36.0) == pytest.approx(10.0)  # km/h -> m/s
    assert m.reference["speed"].si_unit == "m/s"
    off = fixcar.mapping_with('signal = "LONG_ACCEL" }', 'signal = "LONG_ACCEL", offset = 0.5 }')
    assert _load(fixcar, off).inputs["ax"].convert(1.0) == pytest.approx(1.5)


def test_wrong_dbc_unit_can_be_overridden_on_purpose(fixcar):
    new = 'signal = "WHL_FL", unit = "m/s", ignore_dbc_unit = true }'
    p = fixcar.mapping_with('signal = "WHL_FL" }', new)
    r = _load(fixcar, p).params.rolling_radius[0]
    assert _load(fixcar, p).inputs["ws_fl"].convert(10.0) == pytest.approx(10.0 / r)


def test_params_on_the_command_line_override_and_make_them_optional(fixcar, capsys):
    no_params = fixcar.mapping_with('params = "cr_vehicle2"\n', "")
    with pytest.raises(ConfigError, match="needs params"):
        _load(fixcar, no_params)
    assert _load(fixcar, no_params, params="peugeot406").params.name == "peugeot406"
    rc, out, err = fixcar.replay(capsys, "--params", "peugeot406", "--json", mapping=no_params)
    assert rc == 0, err
    assert json.loads(out)["params"] == "peugeot406"


def test_broken_unrelated_message_is_one_named_warning(fixcar, capsys):
    rc, _out, err = fixcar.replay(capsys)
    assert rc == 0
    warn = [x for x in err.splitlines() if "broken message" in x]
    assert len(warn) == 1 and "HUD_DISPLAY" in warn[0] and "overlapping" in warn[0]


def test_reference_is_written_in_si(fixcar, capsys):
    rc, _out, err = fixcar.replay(capsys)
    assert rc == 0, err
    with (fixcar.tmp / "out" / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))
    speeds = [float(r["ref_speed"]) for r in rows[10:]]
    assert min(speeds) > 12.9 and max(speeds) < 17.1  # m/s (the log's SPEED is 46..61 km/h)
    doc = json.loads((fixcar.tmp / "out" / "summary.json").read_text())
    assert doc["reference_units"] == {"speed": "m/s"}


def _series(fixcar, log=None):
    from vecu import dbc as ours
    from vecu.ecu.com.codec import Codec
    from vecu.ecu.runtime.iomap import REQUIRED_INPUTS
    from vecu.tools.inspect.logio import read_log
    from vecu.tools.mapping.series import input_series

    codec = Codec.from_dbc(ours.path(ours.INPUTS), required=REQUIRED_INPUTS)
    db = load_foreign_dbc(fixcar.dbc)
    return input_series(read_log(log or fixcar.log), _load(fixcar), db, codec)


def test_the_last_frame_of_a_cycle_wins(fixcar):
    """Two frames of one message in a cycle (a faster sender): the later one is held."""
    t0, i, timed = float(fixcar.lines()[0][1:18]) - 0.00135, 0, []
    for x in fixcar.lines():
        if " can0 1A0#" in x:  # at 6 and 7 ms into cycle i: the same 10 ms cycle
            timed.append((t0 + 0.01 * i + 0.006, "(%.6f) can0 1A0#0000000000000000"))
            timed.append((t0 + 0.01 * i + 0.007, "(%.6f)" + x[x.index(")") + 1 :]))
            i += 1
        else:
            timed.append((float(x[1 : x.index(")")]), "%s" + x[x.index(")") + 1 :]))
    lines = [fmt % t if fmt.startswith("(") else f"({t:.6f}){fmt[2:]}" for t, fmt in sorted(timed)]
    got = _series(fixcar, fixcar.log_with(lines)).values["ws_fl"]
    assert np.nanmin(got) > 30.0 and np.isfinite(got[1:]).all()  # [rad/s] never the zeros


def test_two_part_steering_is_summed(fixcar):
    """STEER_ANGLE (1.5 deg steps) + STEER_FRACTION (0.1 deg) is the angle to 0.05 deg."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "make_fixture", fixcar.log.parent / "make_fixture.py"
    )
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    s = _series(fixcar)
    k = np.arange(5, 590)  # cycle k holds the STEERING frame sent at (k - 1) * 10 ms + 3.5 ms
    want = np.array([gen.motion((i - 1) * 0.01)["swa_deg"] for i in k])
    err = np.degrees(s.values["swa"][k]) - want
    assert np.max(np.abs(err)) < 0.051
