"""``vecu run --faults``: the fault bus from the command line, reported in the summary.

Pass criteria: exit status 0; summary.json holds what was injected and the ECU's
counters match it (CRC errors = corrupted input frames, unknown IDs = flood frames,
send failures = txfail); the printed summary names the injected faults; the same spec
and seed give the same traffic log (deterministic).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import cantools

from vecu import dbc
from vecu.tools.cli import main

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

DATA = Path(__file__).parent.parent / "data" / "faults"


def _run(tmp_path: Path, name: str, faults: str) -> tuple[dict, str]:
    out = tmp_path / name
    argv = ["run", "--model", "twotrack", "--duration", "3", "--no-progress", "--no-report"]
    assert main([*argv, "--out", str(out), "--faults", faults]) == 0
    doc = json.loads((out / "summary.json").read_text())
    return doc, hashlib.sha256((out / "traffic.log").read_bytes()).hexdigest()


def test_vecu_run_with_a_fault_spec(tmp_path, capsys):
    spec = "seed=5; corrupt=0.02:ids=0xA0/0xB0; flood:id=0x123,count=10; txfail:start=1,stop=1.1"
    doc, sha = _run(tmp_path, "a", spec)
    text = capsys.readouterr().out
    f, c = doc["faults"], doc["counters"]
    assert "faults injected (seed 5)" in text
    assert (
        c["e2e"]["WHEEL_SPEED_FRONT"]["10"] + c["e2e"]["IMU_ACCEL_YAW"]["10"]
        == f["injected"]["corrupt"]
    )
    assert c["unknown_id"] >= f["injected"]["flood"] == 10 * c["cycles"]
    assert c["tx_errors"] == f["injected"]["txfail"] == 10 * N_OUT
    assert f["max_tx_per_cycle"] == N_OUT
    assert _run(tmp_path, "b", spec)[1] == sha


def test_vecu_run_with_a_fault_file(tmp_path):
    doc, _ = _run(tmp_path, "toml", str(DATA / "mixed.toml"))
    inj = doc["faults"]["injected"]
    assert set(inj) == {"drop", "corrupt", "flood", "txfail"}
    assert doc["counters"]["babbling_cycles"] == doc["counters"]["cycles"]
