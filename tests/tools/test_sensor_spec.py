"""``catalogue:NAME[@ONSET]`` as a sensor spec (``tools.cli.plantopts.sensor_config``): the
realistic preset plus that case of ``plant.sensors.faults.catalogue()``, its onset moved when
given; an unknown NAME or a bad ONSET is one sentence, exit status 2; ``--help`` says so."""

from __future__ import annotations

import dataclasses

import pytest

from vecu.plant.sensors.config import SensorConfig
from vecu.plant.sensors.faults import catalogue
from vecu.tools.cli import main
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.plantopts import sensor_config


def test_catalogue_name_is_realistic_plus_that_case():
    cfg = sensor_config("catalogue:wheel_stuck_FL")
    assert cfg == dataclasses.replace(
        SensorConfig.realistic(), faults=catalogue()["wheel_stuck_FL"]
    )
    assert cfg.faults[0].onset == 2.0


def test_catalogue_onset_is_replaced():
    cfg = sensor_config("catalogue:gyro_offset_5deg@3.5")
    (f,) = cfg.faults
    assert f.onset == 3.5 and f.end is None
    assert dataclasses.replace(f, onset=2.0) == catalogue()["gyro_offset_5deg"][0]
    assert sensor_config("catalogue:gyro_stuck@0").faults[0].onset == 0.0


@pytest.mark.parametrize(
    ("spec", "needles"),
    [("catalogue:nope", ["'nope'", "wheel_stuck_FL", "delay_abs_1"]),
     ("catalogue:", ["''", "gyro_stuck"]),
     ("catalogue:gyro_stuck@soon", ["onset", ">= 0 s"]),
     ("catalogue:gyro_stuck@-1", ["onset"]),
     ("catalogue:gyro_stuck@nan", ["onset"])],
)  # fmt: skip
def test_bad_catalogue_spec_is_one_sentence(spec, needles):
    with pytest.raises(UserError) as exc:
        sensor_config(spec)
    text = str(exc.value)
    assert "\n" not in text and text.startswith("--sensors")
    for n in needles:
        assert n in text


def test_vecu_run_with_an_unknown_case_exits_2_before_running(capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--sensors", "catalogue:gyro_stuk", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gyro_stuk" in err[0] and "gyro_stuck" in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("command", ["run", "plant"])
def test_help_names_fault_tables_and_the_catalogue(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "[[fault]]" in text and "catalogue:NAME" in text
