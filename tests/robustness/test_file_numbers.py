"""Numbers in a user's file that do not fit the tables they go into (found by
test_property_cli.py: OverflowError and UFuncTypeError tracebacks).

* A DBC: each is a ``ConfigError`` of the codec (``ecu.com.layout``), so ``vecu dump``
  decodes such a file with cantools alone, without E2E verdicts, and the ECU refuses it.
* A sensor file (``plant.sensors.config``): an integer beyond int64 for an integer setting,
  or for a float one (it was taken unchecked), is one sentence naming the setting.
* A run's estimates.csv (``tools.report.rundata``): a flag or code column that holds no
  integer in its range (NaN was cast to int8 with numpy's RuntimeWarning), a value beyond
  ``MAX_CELL`` (1e308 overflowed the squares of the metrics, the same warning)."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import LOG, digest, one_sentence

from vecu.common.errors import ConfigError
from vecu.ecu.com.codec import Codec, load_database

ROOT = Path(__file__).resolve().parents[2]
INPUTS = ROOT / "dbc" / "vecu_inputs.dbc"
EDITS = {  # (text in dbc/vecu_inputs.dbc, replaced by), what the ConfigError names
    "range to infinity": (("[0|655.34]", "[0|1e999]"), "not finite raws"),
    "factor infinite": (("(0.01,0) [0|655.34]", "(1e999,0) [0|655.34]"), "not a finite number"),
    "cycle time huge": (('"GenMsgCycleTime" BO_ 160 10;', '"GenMsgCycleTime" BO_ 160 1e30;'),
                        "GenMsgCycleTime"),
    "invalid raw huge": (("WS_FL 65535;", "WS_FL 99999999999999999999999;"), "InvalidRaw"),
    "data ID infinite": (('"E2E_DataID" BO_ 160 160;', '"E2E_DataID" BO_ 160 1e999;'),
                         "E2E_DataID"),
}  # fmt: skip


@pytest.fixture(params=list(EDITS))
def edited(request, tmp_path):
    (old, new), needle = EDITS[request.param]
    text = INPUTS.read_text()
    assert old in text
    p = tmp_path / "edited.dbc"
    p.write_text(text.replace(old, new, 1))
    return p, needle


def test_the_codec_refuses_a_number_it_cannot_hold(edited):
    path, needle = edited
    with pytest.raises(ConfigError, match=needle):
        Codec(load_database([path]), require_cycle_time=False)


def test_dump_decodes_such_a_dbc_without_a_traceback(vecu, edited):
    path, _ = edited
    before = digest(path)
    rc, _, err = vecu(["dump", LOG, "--dbc", path, "--no-progress"])
    assert rc in (0, 2), err  # decoded by cantools, or refused by it: never a traceback
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    assert digest(path) == before


SENSORS = ROOT / "tests" / "data" / "plant_sensors" / "sensors_example.toml"


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("timer_res_ns = 500", "timer_res_ns = 99999999999999999999999", "timer_res_ns"),
        ("sigma_ax = 0.05", "sigma_ax = 99999999999999999999999", "sigma_ax"),
        ("sigma_ax = 0.05", "sigma_ax = -3", "sigma_ax must not be negative"),
    ],
)
def test_a_sensor_setting_beyond_the_models_is_one_sentence(vecu, tmp_path, old, new, needle):
    text = SENSORS.read_text()
    assert old in text
    f = tmp_path / "sensors.toml"
    f.write_text(text.replace(old, new))
    rc, _, err = vecu(["plant", "--lockstep", "--duration", "0.02", "--sensors", f])
    assert rc == 2
    one_sentence(err, "sensors.toml", needle)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    from vecu.tools.cli import main

    run = tmp_path_factory.mktemp("run") / "run"
    rc = main(["run", "--duration", "0.2", "--no-report", "--no-progress", "--out", str(run)])
    assert rc in (0, 1)
    return run


def _edited_run(run_folder: Path, tmp_path: Path, column: str, value: str) -> Path:
    """A copy of the run folder with ``column`` of data row 3 of estimates.csv set to ``value``."""
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    rows = (run / "estimates.csv").read_text().splitlines()
    j = rows[0].split(",").index(column)
    cells = rows[3].split(",")
    cells[j] = value
    rows[3] = ",".join(cells)
    (run / "estimates.csv").write_text("\n".join(rows) + "\n")
    return run


@pytest.mark.parametrize(
    ("column", "value", "needle"),
    [
        ("valid", "nan", "valid is nan in data row 3"),  # cast to int8: numpy's warning
        ("valid", "0.5", "valid is 0.5 in data row 3"),  # was taken as 0
        ("valid", "-1", "valid is -1 in data row 3"),
        ("est_vx", "1e308", "est_vx is 1e+308 in data row 3, beyond"),  # metrics' squares
        ("true_fx_FL", "-inf", "true_fx_FL is -inf in data row 3, beyond"),
    ],
)
def test_a_run_table_value_out_of_range_is_one_sentence(vecu, run_folder, tmp_path, column,
                                                        value, needle):  # fmt: skip
    run = _edited_run(run_folder, tmp_path, column, value)
    rc, _, err = vecu(["report", run, "--out", tmp_path / "rep", "--no-progress"])
    assert rc == 2
    one_sentence(err, "estimates.csv", needle)
