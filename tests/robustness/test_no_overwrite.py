"""A user's file is never overwritten (issue 23, part A): an output that is one of the inputs,
an output folder that holds one, an existing file the command did not write, a folder another
replay is writing; each refused in one sentence, the file left byte for byte as it was."""

from __future__ import annotations

import os
import shutil
import sys
import zipfile
from pathlib import Path

import pytest

from vecu.ecu.observer.params import PARAMS_DIR
from vecu.tools.cli import fileio, outdir
from vecu.tools.fmu import doc

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import DATA, digest, leftovers, one_sentence

ROOT = Path(__file__).resolve().parents[2]
FIXCAR = DATA / "replay"
MODEL_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" generationTool="test" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="T" canHandleVariableCommunicationStepSize="false"/>
  <ModelVariables>
    <ScalarVariable name="theta" causality="parameter"><Real start="1"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>
"""


def _fmu(path: Path) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", MODEL_DESCRIPTION)
    return path


# --- 1. vecu fmu doc -o ------------------------------------------------------------------
def test_fmu_doc_never_writes_over_the_fmu(vecu, tmp_path):
    fmu = _fmu(tmp_path / "ecu.fmu")
    before = digest(fmu)
    rc, _, err = vecu(["fmu", "doc", fmu, "-o", fmu])
    assert rc == 2
    one_sentence(err, "-o", "is also the input given as FMU")
    assert digest(fmu) == before and not leftovers(tmp_path)


def test_fmu_doc_refuses_a_file_it_did_not_write(vecu, tmp_path):
    fmu = _fmu(tmp_path / "ecu.fmu")
    notes = tmp_path / "notes.md"
    notes.write_text("# My notes\nhand-written\n")
    rc, _, err = vecu(["fmu", "doc", fmu, "-o", notes])
    assert rc == 2
    one_sentence(err, "-o", "notes.md", "remove it or give another name")
    assert notes.read_text() == "# My notes\nhand-written\n" and not leftovers(tmp_path)


def test_fmu_doc_regenerates_its_own_page(vecu, tmp_path):
    fmu = _fmu(tmp_path / "ecu.fmu")
    page = tmp_path / "FMU.md"
    page.write_text(f"{doc.HEADER}\n\nan older table\n")
    rc, _, err = vecu(["fmu", "doc", fmu, "-o", page])
    assert rc == 0, err
    assert page.read_text() == doc.render(MODEL_DESCRIPTION)
    rc, _, err = vecu(["fmu", "doc", fmu, "-o", tmp_path / "new.md"])  # a new file: written
    assert rc == 0, err


def test_the_shipped_fmu_page_can_be_regenerated():
    """`vecu fmu doc -o docs/FMU.md` (the documented way) passes the output check."""
    page = ROOT / "docs" / "FMU.md"
    assert page.read_text().splitlines()[0] == doc.HEADER
    assert fileio.check_output_file(page, "-o", header=doc.HEADER) == page


# --- 2. vecu mapping suggest --out ---------------------------------------------------------
def test_mapping_suggest_keeps_an_existing_mapping(vecu, tmp_path, no_work):
    mine = tmp_path / "fixcar.toml"
    shutil.copy(FIXCAR / "fixcar.toml", mine)
    before = digest(mine)
    no_work("vecu.tools.mapping.dbcload.load_foreign_dbc")
    rc, _, err = vecu(["mapping", "suggest", "--dbc", FIXCAR / "fixcar.dbc", "--out", mine])
    assert rc == 2
    one_sentence(err, "--out", "exists", "another name", "--force")
    assert digest(mine) == before and not leftovers(tmp_path)


def test_mapping_suggest_force_replaces_it(vecu, tmp_path):
    mine = tmp_path / "fixcar.toml"
    mine.write_text("# old\n")
    rc, _, err = vecu(["mapping", "suggest", "--dbc", FIXCAR / "fixcar.dbc", "--out", mine,
                       "--force"])  # fmt: skip
    assert rc == 0, err
    assert mine.read_text().startswith("# Drafted by `vecu mapping suggest`")


# --- 3. vecu run --out D never holds its inputs ------------------------------------------
RUN_INPUTS = {
    "--scenario": ("traffic.log", ROOT / "plant" / "scenarios" / "step_steer.toml"),
    "--params": ("summary.json", PARAMS_DIR / "cr_vehicle2.toml"),
    "--sensors": ("estimates.csv", DATA / "plant_sensors" / "sensors_example.toml"),
}


@pytest.mark.parametrize("option", list(RUN_INPUTS))
def test_run_out_folder_never_holds_an_input(vecu, tmp_path, no_work, option):
    """The user's file, valid as that input, named as a file the run writes into D."""
    name, source = RUN_INPUTS[option]
    d = tmp_path / "D"
    d.mkdir()
    src = d / name
    shutil.copy(source, src)
    before = digest(src)
    no_work("vecu.tools.cli.commands.run.EmbeddedRun")
    argv = ["run", "--model", "twotrack", "--duration", "0.5", "--no-report", "--out", d]
    rc, _, err = vecu([*argv, option, src])
    assert rc == 2
    one_sentence(err, "--out", f"holds the input given as {option}")
    assert digest(src) == before and sorted(p.name for p in d.iterdir()) == [name]


# --- 4. replay outputs are never one of its inputs ---------------------------------------
def _replay_inputs(tmp_path: Path) -> dict[str, Path]:
    files = {}
    for name in ("fixcar.log", "fixcar.dbc", "fixcar.toml"):
        files[name] = tmp_path / name
        shutil.copy(FIXCAR / name, files[name])
    files["params"] = tmp_path / "car.toml"
    shutil.copy(PARAMS_DIR / "cr_vehicle2.toml", files["params"])
    return files


@pytest.mark.parametrize(
    ("which", "needle"),
    [("fixcar.log", "LOG"), ("fixcar.dbc", "--dbc"), ("fixcar.toml", "--mapping"),
     ("params", "--params")],
)  # fmt: skip
def test_replay_log_is_never_an_input(vecu, tmp_path, no_work, which, needle):
    f = _replay_inputs(tmp_path)
    before = {p: digest(p) for p in f.values()}
    no_work("vecu.tools.cli.commands.replay.Replayer")
    rc, _, err = vecu(["replay", f["fixcar.log"], "--dbc", f["fixcar.dbc"], "--mapping",
                       f["fixcar.toml"], "--params", f["params"], "--out", tmp_path / "o",
                       "--log", f[which]])  # fmt: skip
    assert rc == 2
    one_sentence(err, "--log", f"is also the input given as {needle}")
    assert {p: digest(p) for p in f.values()} == before
    assert not (tmp_path / "o").exists() and not leftovers(tmp_path)


def test_replay_out_folder_never_holds_an_input(vecu, tmp_path, no_work):
    """A mapping kept as OUT/summary.json would be replaced by the replay's summary."""
    f = _replay_inputs(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    mapping = out / "summary.json"
    shutil.copy(f["fixcar.toml"], mapping)
    before = digest(mapping)
    no_work("vecu.tools.cli.commands.replay.Replayer")
    rc, _, err = vecu(["replay", f["fixcar.log"], "--dbc", f["fixcar.dbc"], "--mapping",
                       mapping, "--out", out])  # fmt: skip
    assert rc == 2
    one_sentence(err, "--out", "holds the input given as --mapping")
    assert digest(mapping) == before and sorted(p.name for p in out.iterdir()) == [mapping.name]


# --- 5. one replay at a time in a folder -------------------------------------------------
def test_replay_refuses_a_folder_another_process_writes(vecu, tmp_path):
    out = tmp_path / "o"
    argv = ["replay", FIXCAR / "fixcar.log", "--dbc", FIXCAR / "fixcar.dbc", "--mapping",
            FIXCAR / "fixcar.toml", "--out", out]  # fmt: skip
    with outdir.OutputDir(out, "--out"):  # another writer holds the folder's lock
        rc, _, err = vecu(argv)
        assert rc == 2
        one_sentence(err, "--out", "in use by another vecu process")
        assert sorted(p.name for p in out.iterdir()) == [fileio.LOCK_NAME]
    rc, _, err = vecu(argv)
    assert rc == 0, err
    assert {"ecu.log", "estimates.csv", "summary.json"} <= {p.name for p in out.iterdir()}
    assert not leftovers(tmp_path)
