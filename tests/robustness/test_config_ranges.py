"""Numbers from files are finite and in range: fault specs and sensor TOML."""

from __future__ import annotations

import pytest

from vecu.common.errors import ConfigError
from vecu.plant.sensors import load_toml
from vecu.tools.faults.config import MAX_COUNT, parse_spec


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("corrupt=0.1:bits=100", "bits must be 1 .. 64"),
        ("corrupt=0.1:bits=65", "bits must be 1 .. 64"),
        ("timestamp=0.1:jump=nan", "jump must be a finite number"),
        ("timestamp=0.1:jump=inf", "jump must be a finite number"),
        ("drop=nan", "rate must be a finite number"),
        ("drop=1", "drops every frame"),
        ("drop=1.0", "drops every frame"),
        ("delay=0.1:start=nan", "start must be a finite number"),
        (f"flood:id=0x123,count={MAX_COUNT + 1}", f"at most {MAX_COUNT}"),
        (f"delay=0.1:cycles={MAX_COUNT + 1}", f"at most {MAX_COUNT}"),
        ("drop=0.1:ids=0x40000000", "ids must be CAN IDs"),
    ],
)
def test_fault_numbers_out_of_range(spec, needle):
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(".", r"\.")):
        parse_spec(spec)


@pytest.mark.parametrize(
    "spec", ["corrupt=0.1:bits=64", "drop=1:ids=0xA0", "drop:start=1,stop=2", "drop=0.999"]
)
def test_fault_numbers_in_range(spec):
    assert parse_spec(spec).faults


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("[imu]\nsigma_ax = nan\n", "sigma_ax must be a finite number"),
        ("[imu]\nsigma_ay = inf\n", "sigma_ay must be a finite number"),
        ("[sas]\nsigma = -inf\n", "sigma must be a finite number"),
        ("[abs]\npitch_error = nan\n", "pitch_error must be a finite number"),
        ("[imu]\nsigma_ax = -0.1\n", "must not be negative"),
        ("[abs]\nteeth = 100000\n", "abs.teeth must be 2 .. 1000"),
        ("[abs]\nring = 100000000\n", "abs.ring must be 8 .. 65536"),
    ],
)
def test_sensor_numbers_out_of_range(tmp_path, body, needle):
    p = tmp_path / "s.toml"
    p.write_text(body)
    with pytest.raises(ConfigError, match=needle):
        load_toml(p)
