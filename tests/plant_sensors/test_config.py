"""Sensor configuration: presets and the TOML loader's one-sentence errors."""

from __future__ import annotations

import pytest

from vecu.common.errors import ConfigError
from vecu.plant.sensors import SensorConfig, load_toml


def test_presets():
    ideal = SensorConfig.ideal()
    assert not (ideal.abs.enabled or ideal.imu.enabled or ideal.sas.enabled)
    real = SensorConfig.realistic()
    assert real.abs.enabled and real.abs.teeth == 48 and real.abs.pitch_error > 0
    assert real.imu.gravity and real.imu.sigma_ax > 0


def test_toml_overrides_a_base(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "ideal"\n[imu]\nenabled = true\nsigma_ax = 1\n[abs]\nteeth = 60\n')
    cfg = load_toml(p)
    assert cfg.imu.enabled and cfg.imu.sigma_ax == 1.0
    assert cfg.abs.teeth == 60 and not cfg.abs.enabled
    assert not cfg.sas.enabled


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[imu]\nsigma = 1\n", "unknown setting 'sigma'"),
        ("[abs]\nteeth = 'many'\n", "teeth must be a int"),
        ("[abs]\npitch_error = 0.5\n", "pitch_error"),
        ("[radar]\n", "unknown section 'radar'"),
        ('base = "perfect"\n', "base must be one of"),
        ("[imu\n", "not valid TOML"),
        ("[sas]\nsigma = -1.0\n", "must not be negative"),
    ],
)
def test_bad_file_is_one_sentence(tmp_path, text, needle):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_toml(p)
    msg = str(info.value)
    assert needle in msg and "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_toml(tmp_path / "nope.toml")


def test_shipped_example_file_loads():
    from pathlib import Path

    p = Path(__file__).parents[1] / "data" / "plant_sensors" / "sensors_example.toml"
    cfg = load_toml(p)
    assert cfg.abs.pitch_error == 0.01 and cfg.abs.timer_res_ns == 500
    assert cfg.imu.sigma_ax == 0.05 and cfg.imu.bias_sigma_ay == 0.0
    assert cfg.imu.sigma_ay == SensorConfig.realistic().imu.sigma_ay  # untouched: the base
    assert not cfg.sas.enabled
