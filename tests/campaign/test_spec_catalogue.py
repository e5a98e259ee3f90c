"""A campaign's ``sweep.sensors`` takes ``catalogue:NAME[@ONSET]``: kept as given in each
cell (and its ``vecu run`` line), checked when the spec loads (an unknown case: one sentence
naming sweep.sensors and listing the cases)."""

from __future__ import annotations

import pytest

from tests.campaign.conftest import write_spec
from vecu.common.errors import ConfigError
from vecu.plant.sensors.faults import catalogue
from vecu.tools.campaign.cell import rerun_line
from vecu.tools.campaign.spec import load_spec

SPEC = """
duration = 3.0
[sweep]
scenarios = ["paper_braking_in_turn"]
models = ["twotrack"]
modes = ["paper"]
sensors = {sensors}
"""


def test_catalogue_cases_are_sweep_values(tmp_path):
    sensors = '["realistic", "catalogue:wheel_stuck_FL", "catalogue:gyro_stuck@2.5"]'
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC.format(sensors=sensors)))
    got = [c.sensors for c in spec.cells]
    assert got == ["realistic", "catalogue:wheel_stuck_FL", "catalogue:gyro_stuck@2.5"]
    assert "--sensors catalogue:gyro_stuck@2.5" in rerun_line(spec.cells[2])


def test_unknown_catalogue_case_fails_when_the_spec_loads(tmp_path):
    path = write_spec(tmp_path / "s.toml", SPEC.format(sensors='["catalogue:gyro_stuk"]'))
    with pytest.raises(ConfigError) as exc:
        load_spec(path)
    text = str(exc.value)
    assert "\n" not in text and "sweep.sensors" in text and "'gyro_stuk'" in text
    assert all(name in text for name in catalogue())


@pytest.mark.parametrize(
    ("body", "says"),
    [
        ('base = "realistic"\n[[fault]]\nkind = "wheel_scael"\nwheels = ["RR"]\n', "wheel_scael"),
        (
            'base = "realistic"\n[[fault]]\nkind = "wheel_scale"\nsize = 9.0\nwheels = ["RR"]\n',
            "size",
        ),
        ("base = \n", "bad.toml"),
    ],
)
def test_a_bad_sensor_file_fails_when_the_spec_loads(tmp_path, body, says):
    """Not in each of the campaign's runs (every one of them an error row, after the cluster
    started): the spec names the file and what is wrong with it, in one sentence."""
    (tmp_path / "bad.toml").write_text(body)
    path = write_spec(tmp_path / "s.toml", SPEC.format(sensors='["realistic", "bad.toml"]'))
    with pytest.raises(ConfigError) as exc:
        load_spec(path)
    text = str(exc.value)
    assert "\n" not in text and says in text and str(path) in text


def test_a_missing_sensor_file_fails_when_the_spec_loads(tmp_path):
    path = write_spec(tmp_path / "s.toml", SPEC.format(sensors='["gone.toml"]'))
    with pytest.raises(ConfigError) as exc:
        load_spec(path)
    assert "gone.toml" in str(exc.value)
