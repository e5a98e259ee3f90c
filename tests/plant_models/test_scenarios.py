"""Scenario registry and files, plant parameter files, model and step validation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vecu.common.errors import ConfigError
from vecu.plant import scenarios
from vecu.plant.actuators import load_plant_params
from vecu.plant.models.multibody import mb_parameters
from vecu.plant.simulator import Simulation

REQUIRED = ("paper_braking_in_turn", "accel_then_brake", "sine_with_dwell", "step_steer")

GOOD = """
name = "custom"
description = "a test scenario"
duration = 2.0
initial_speed = 10.0
vehicle = 2
[[longitudinal]]
t = 0.0
mode = "speed"
speed = 10.0
[lateral]
mode = "swa"
points = [[0.0, 0.0], [1.0, 5.0]]
"""


def test_registry_lists_the_required_scenarios():
    assert set(REQUIRED) <= set(scenarios.names())
    assert scenarios.DEFAULT == "paper_braking_in_turn"


@pytest.mark.parametrize("name", scenarios.names())
def test_every_shipped_scenario_loads(name):
    sc = scenarios.load(name)
    assert sc.name == name and sc.description
    assert sc.duration > 0 and sc.initial_speed >= 3.0 and sc.vehicle in (1, 2, 3)


def test_paper_scenario_is_the_papers():
    sc = scenarios.load("paper_braking_in_turn")
    assert math.isclose(sc.initial_speed * 3.6, 70.0, rel_tol=1e-4)
    assert sc.lateral.mode == "curvature" and sc.lateral.points[-1][1] == pytest.approx(0.01)
    brake = [s for s in sc.longitudinal if s.brake_force > 0]
    assert brake[0].t == 4.0 and brake[0].brake_force == 400.0  # 40 daN from t = 4 s


def test_unknown_scenario_names_the_valid_ones():
    with pytest.raises(ConfigError) as exc:
        scenarios.load("no_such_scenario")
    msg = str(exc.value)
    assert "no_such_scenario" in msg and all(n in msg for n in REQUIRED)
    assert msg.count(".") <= 1 and "\n" not in msg


def test_a_good_custom_file_loads(tmp_path: Path):
    f = tmp_path / "custom.toml"
    f.write_text(GOOD)
    sc = scenarios.load_file(f)
    assert sc.lateral.points == ((0.0, 0.0), (1.0, 5.0))


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("duration = 2.0", "", "duration"),
        ("duration = 2.0", "duration = -1.0", "duration"),
        ("initial_speed = 10.0", "initial_speed = 1.0", "initial_speed"),
        ("vehicle = 2", "vehicle = 4", "vehicle"),
        ('mode = "speed"', 'mode = "cruise"', "longitudinal[0].mode"),
        ("\nspeed = 10.0", "\nspeed = 200.0", "longitudinal[0].speed"),
        ('mode = "swa"', 'mode = "wiggle"', "lateral.mode"),
        ("[[0.0, 0.0], [1.0, 5.0]]", "[[1.0, 0.0], [0.5, 5.0]]", "lateral.points"),
        ('description = "a test scenario"', "", "description"),
    ],
)
def test_bad_field_is_named(tmp_path: Path, old, new, field):
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace(old, new))
    with pytest.raises(ConfigError) as exc:
        scenarios.load_file(f)
    msg = str(exc.value)
    assert str(f) in msg and field in msg and "\n" not in msg


def test_invalid_toml_and_missing_file(tmp_path: Path):
    f = tmp_path / "broken.toml"
    f.write_text("name = ")
    with pytest.raises(ConfigError, match=r"broken\.toml"):
        scenarios.load_file(f)
    with pytest.raises(ConfigError, match="does not exist"):
        scenarios.load_file(tmp_path / "absent.toml")


def test_bad_model_name_lists_the_models():
    with pytest.raises(ConfigError, match=r"unknown vehicle model 'abc'.*mb, twotrack"):
        Simulation("step_steer", model="abc")


def test_bad_step_and_sample_rate():
    with pytest.raises(ConfigError, match="dt"):
        Simulation("step_steer", model="twotrack", dt=0.5)
    sim = Simulation("step_steer", model="twotrack")
    with pytest.raises(ConfigError, match="sample rate"):
        sim.run(rate_hz=300.0)  # 3.33 ms is not a whole number of 1 ms steps


def test_parameter_set_4_has_no_multibody_model():
    with pytest.raises(ConfigError, match="use one of 1, 2, 3"):
        mb_parameters(4)


def test_plant_params_exist_for_the_mb_sets_and_are_validated():
    for n in (1, 2, 3):
        p = load_plant_params(n)
        assert 0.0 <= p.brake_balance_front <= 1.0 and p.steering_ratio > 1.0
    with pytest.raises(ConfigError, match="available: 1, 2, 3"):
        load_plant_params(7)
