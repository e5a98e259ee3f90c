"""Bad use of the FMU is an FMI error with one sentence in its log; a params file that
does not load is refused at build time (exit 2, one sentence) and at instantiation."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from vecu.tools.fmu.cosim import FmuInstance

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")


def one_sentence(fmu: FmuInstance) -> str:
    """The FMU's error messages hold one sentence of ours (pythonfmu's own prefix line
    ``Fatal py exception encountered: [call] PyObject_CallMethod`` aside)."""
    errors = [text for status, text in fmu.messages if status >= fmi2Error]
    assert len(errors) == 1, fmu.messages
    lines = errors[0].splitlines()
    assert lines[0].startswith("Fatal py exception encountered: ["), lines
    assert len(lines) == 2, lines
    sentence = lines[1]
    assert "Traceback" not in sentence and not re.search(r"\w\. [A-Z]", sentence), sentence
    return sentence


def failing(call) -> int:
    with pytest.raises(FMICallException) as info:
        call()
    return info.value.status


def test_missing_input_signal_set(fmu_path: Path) -> None:
    with FmuInstance(fmu_path, log=True) as fmu:
        fmu.initialize()
        names = fmu.names("input", False)
        for name in names:
            if name != "IMU_ACCEL_YAW.AY":
                fmu.set(name, 0)
        assert failing(lambda: fmu.step(0.0)) >= fmi2Error
        s = one_sentence(fmu)
    assert "input IMU_ACCEL_YAW.AY of the signal port set was never set" in s


def test_missing_input_bus_set(fmu_path: Path) -> None:
    with FmuInstance(fmu_path, log=True, port_set="bus") as fmu:
        fmu.initialize()
        for name in fmu.names("input", True):
            if "STEERING_ANGLE" not in name:
                fmu.set(name, 0)
        assert failing(lambda: fmu.step(0.0)) >= fmi2Error
        s = one_sentence(fmu)
    assert "bus.STEERING_ANGLE.byte0 (and 8 more) of the bus port set was never set" in s


@pytest.mark.parametrize("step", [0.02, 0.001])
def test_step_other_than_the_ecu_cycle(fmu_path: Path, step: float) -> None:
    with FmuInstance(fmu_path, log=True) as fmu:
        fmu.initialize()
        for name in fmu.names("input", False):
            fmu.set(name, 0)
        assert failing(lambda: fmu.step(0.0, step)) >= fmi2Error
        s = one_sentence(fmu)
    assert f"the communication step is {step * 1e3:g} ms but the ECU runs a 10 ms cycle" in s


def test_params_file_that_does_not_load_at_instantiation(fmu_path: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\nmass = 1\n")
    with FmuInstance(fmu_path, log=True, params=str(bad)) as fmu:
        assert failing(fmu.initialize) >= fmi2Error
        s = one_sentence(fmu)
    assert s.startswith(f"parameter params: {bad}: not valid TOML")


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("params", "no_such_car", "parameter params: vehicle parameter file"),
        ("mode", "fast", "parameter mode is 'fast'; give one of auto, paper"),
        ("theta", 0.5, "parameter theta is 0.5 1/s; give 1 .. 1000 1/s"),
        ("port_set", "can", "parameter port_set is 'can'; give signal or bus"),
    ],
)
def test_bad_parameter(fmu_path: Path, name: str, value, expected: str) -> None:
    with FmuInstance(fmu_path, log=True, **{name: value}) as fmu:
        assert failing(fmu.initialize) >= fmi2Error
        assert one_sentence(fmu).startswith(expected)


def test_bus_byte_out_of_range(fmu_path: Path) -> None:
    with FmuInstance(fmu_path, log=True, port_set="bus") as fmu:
        fmu.initialize()
        assert failing(lambda: fmu.set("bus.IMU_ACCEL_YAW.byte3", 256)) >= fmi2Error
        assert (
            one_sentence(fmu) == "input bus.IMU_ACCEL_YAW.byte3 = 256 is not a byte; give 0 .. 255"
        )
