"""A mapping entry gives the value its docstring's formula gives (``tools.mapping.file``):

    value = sign * unit_factor * (scale * (x_1 + ... + x_n) + offset)

with ``sign = -1`` and an offset (the offset is turned by the sign too), and a
``road_wheel_angle`` input delivered as the steering-wheel angle the ECU takes: the road-wheel
angle times the vehicle's steering ratio. On the fixcar fixture (tests/data/replay/).
"""

from __future__ import annotations

import math

import pytest

from vecu.ecu.observer import load_params
from vecu.tools.mapping.dbcload import load_foreign_dbc
from vecu.tools.mapping.file import load_mapping

DEG = math.pi / 180.0


def _load(fixcar, path):
    return load_mapping(path, load_foreign_dbc(fixcar.dbc))


@pytest.mark.parametrize("x", [-12.5, 0.0, 3.0, 40.0])
def test_sign_scale_and_offset_follow_the_formula(fixcar, x: float):
    # yaw_rate: deg/s in the DBC, positive right (sign = -1), here with a scale and an offset
    old = 'signal = "YAW_RATE", sign = -1'
    path = fixcar.mapping_with(old, old + ", scale = 1.5, offset = 0.5")
    src = _load(fixcar, path).inputs["yaw_rate"]
    want = -1.0 * DEG * (1.5 * x + 0.5)
    assert src.convert(x) == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_a_positive_sign_keeps_the_offset_as_it_is(fixcar):
    path = fixcar.mapping_with(
        'signal = "LONG_ACCEL" }', 'signal = "LONG_ACCEL", scale = 2.0, offset = -0.25 }'
    )
    src = _load(fixcar, path).inputs["ax"]
    assert src.convert(1.0) == pytest.approx(2.0 * 1.0 - 0.25)
    # and the sign flipped: every term turns, the offset's too
    path = fixcar.mapping_with(
        'signal = "LONG_ACCEL" }',
        'signal = "LONG_ACCEL", scale = 2.0, offset = -0.25, sign = -1 }',
        name="flipped.toml",
    )
    flipped = _load(fixcar, path).inputs["ax"]
    for x in (-3.0, 0.0, 1.0, 4.5):
        assert flipped.convert(x) == pytest.approx(-src.convert(x), rel=1e-12, abs=1e-15)


def test_a_road_wheel_angle_is_delivered_as_the_steering_wheel_angle(fixcar):
    ratio = load_params("cr_vehicle2").steering_ratio
    assert ratio > 5.0  # (a real steering ratio: the test can tell it was applied)
    swa = _load(fixcar, fixcar.mapping).inputs["swa"]
    path = fixcar.mapping_with("swa = {", "road_wheel_angle = {")
    m = _load(fixcar, path)
    rwa = m.inputs["swa"]  # the ECU's input is the steering-wheel angle either way
    assert m.keys["swa"] == "road_wheel_angle"
    for x in (-2.0, 0.5, 1.0, 3.0):  # [deg] of road-wheel angle
        assert rwa.convert(x) == pytest.approx(x * DEG * ratio, rel=1e-12)
        assert rwa.convert(x) == pytest.approx(ratio * swa.convert(x), rel=1e-12)
