"""The FMU's model description (checked with FMPy), its variables against the DBCs, its
parameters reaching the ECU, docs/FMU.md up to date, and the build command's bad use."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from vecu.tools.fmu import doc
from vecu.tools.fmu.cosim import FmuInstance, cosimulate
from vecu.tools.fmu.ports import input_codec, output_codec

ROOT = Path(__file__).resolve().parents[2]


def test_model_description_is_valid(fmu_path: Path) -> None:
    assert validate_fmu(str(fmu_path)) == []
    md = read_model_description(str(fmu_path))
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.defaultExperiment.stepSize) == 0.01
    names = {v.name: v for v in md.modelVariables}
    for p in ("params", "mode", "theta", "port_set"):
        assert names[p].causality == "parameter" and names[p].variability == "fixed"
    assert names["params"].start == "cr_vehicle2" and names["theta"].unit == "1/s"
    with zipfile.ZipFile(fmu_path) as z:
        assert "resources/params/cr_vehicle2.toml" in z.namelist()
        assert "binaries/linux64/VecuEcu.so" in z.namelist()


def test_every_dbc_signal_is_a_port_with_its_unit(fmu_path: Path) -> None:
    md = read_model_description(str(fmu_path))
    v = {x.name: x for x in md.modelVariables}
    for codec, causality in ((input_codec(), "input"), (output_codec(), "output")):
        lay = codec.layout
        for mi, msg in enumerate(codec.message_names):
            for b in range(int(codec.length[mi])):
                assert v[f"bus.{msg}.byte{b}"].causality == causality
            assert v[f"bus.{msg}.count"].type == "Integer"
            for k in codec.message_slots(mi):
                sig = lay.signal_names[k][1]
                if sig in ("CRC", "COUNTER"):
                    continue
                port = v[f"{msg}.{sig}"]
                assert port.causality == causality
                assert (port.unit or "") == lay.units[k], port.name
    assert v["EST_VEHICLE_SPEED.VX"].unit == "m/s" and v["EST_VEHICLE_SPEED.VX"].type == "Real"
    assert v["EST_VEHICLE_SPEED.VX_VALID"].type == "Boolean"
    assert v["EST_QUALITY.Q_VX"].type == "Integer"
    assert v["WHEEL_SPEED_FRONT.WS_FL"].unit == "rad/s"
    assert v["WHEEL_SPEED_FRONT.WS_FL_QUALITY"].type == "Integer"


def test_docs_fmu_md_is_up_to_date(fmu_path: Path) -> None:
    assert (ROOT / "docs" / "FMU.md").read_text() == doc.render(doc.model_description(fmu_path)), (
        "docs/FMU.md is stale: run `vecu fmu doc -o docs/FMU.md`"
    )


def _run(fmu_path: Path, signal: str = "EST_WHEEL_TORQUE.T_RL", **start):
    with FmuInstance(fmu_path, **start) as fmu:
        got = cosimulate(fmu, "paper_braking_in_turn", model="twotrack", duration=0.4)
    return got.real[signal], int(got.integer["ECU_STATUS.OBSERVER_MODE"][-1])


def test_parameters_reach_the_ecu(fmu_path: Path) -> None:
    base, mode = _run(fmu_path, mode="paper")
    assert mode == 0
    _, mode = _run(fmu_path, mode="extended")
    assert mode == 1
    slow, _ = _run(fmu_path, mode="paper", theta=20.0)
    ok = ~np.isnan(base) & ~np.isnan(slow)
    assert ok.sum() > 10
    assert np.abs(slow[ok] - base[ok]).max() > 10.0  # N m: a slower observer
    fz = "EST_TIRE_FZ.FZ_FL"
    own, _ = _run(fmu_path, fz, mode="paper")
    other, _ = _run(fmu_path, fz, mode="paper", params="cr_vehicle1")
    ok = ~np.isnan(own) & ~np.isnan(other)
    assert ok.sum() > 10
    assert np.abs(other[ok] - own[ok]).max() > 100.0  # N: another vehicle's loads


def _vecu(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vecu.tools.cli", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.parametrize(
    ("params", "expected"),
    [
        ("bad.toml", "vecu fmu: error: bad.toml: not valid TOML"),
        ("no_such_car", "vecu fmu: error: vehicle parameter file"),
        ("missing.toml", "vecu fmu: error: --params: the file 'missing.toml' does not exist"),
    ],
)
def test_build_refuses_params_that_do_not_load(tmp_path: Path, params: str, expected: str) -> None:
    (tmp_path / "bad.toml").write_text("[vehicle\n")
    r = _vecu("fmu", "build", "--params", params, "-o", "x.fmu", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.startswith(expected) and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "x.fmu").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]  # no temporary left


def test_build_refuses_ekf_without_an_estimator(tmp_path: Path) -> None:
    r = _vecu(
        "fmu", "build", "--params", "peugeot406", "--mode", "ekf", "-o", "x.fmu", cwd=tmp_path
    )
    assert r.returncode == 2
    assert r.stderr.startswith("vecu fmu: error: --mode ekf needs an [estimator] section")
    assert list(tmp_path.iterdir()) == []
