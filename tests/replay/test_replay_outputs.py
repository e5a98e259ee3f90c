"""What `vecu replay` writes about its estimates: quality per estimate, units; and its report.

On the first 20 s of the Subaru log (tests/data/subaru-motec/, shipped mapping), replayed
with --with-inputs. The oracle of the quality columns is the ECU's own EST_QUALITY frames in
ecu.log, decoded with cantools: the CSV must say per cycle what the ECU sent on the bus.
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from vecu import dbc
from vecu.ecu.com.codec import load_database
from vecu.tools.cli import main
from vecu.tools.inspect.logio import read_log
from vecu.tools.replay.columns import QUALITY_OF
from vecu.tools.replay.runner import EST_KEYS

DATA = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"
CUT_S = 20.0  # [s] of the log replayed: a stretch at standstill, a turn and a drive


@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("subaru-cut")
    log = tmp / "cut.log"
    with gzip.open(DATA / "can_sample.log.gz", "rt") as src, log.open("w") as dst:
        t0 = None
        for line in src:
            t = float(line[1 : line.index(")")])
            t0 = t if t0 is None else t0
            if t - t0 >= CUT_S:
                break
            dst.write(line)
    out = tmp / "out"
    rc = main(["replay", str(log), "--dbc", str(DATA / "sample_can_spec.dbc"), "--mapping",
               "subaru_motec", "--out", str(out), "--with-inputs", "--json"])  # fmt: skip
    assert rc == 0
    return out


def _table(out: Path) -> dict[str, np.ndarray]:
    with (out / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))  # as the other readers of the file take it
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_quality_columns_are_the_ecus_quality(replay):
    a = _table(replay)
    db = load_database([dbc.path(dbc.OUTPUTS)])
    msg = db.get_message_by_name("EST_QUALITY")
    sent = [db.decode_message(m.arbitration_id, m.data, decode_choices=False)
            for m in read_log(replay / "ecu.log") if m.arbitration_id == msg.frame_id]  # fmt: skip
    assert len(sent) == a["t"].size  # one EST_QUALITY frame per cycle, one row per cycle
    for k in EST_KEYS:
        q = a[f"q_{k}"]
        assert set(np.unique(q)) <= {0, 1, 2}, k
        np.testing.assert_array_equal(q, [s[f"Q_{QUALITY_OF[k]}"] for s in sent], err_msg=k)
        # an estimate is sent invalid (NaN) exactly where its quality is INVALID
        np.testing.assert_array_equal(np.isnan(a[f"est_{k}"]), q == 2, err_msg=k)
    # the stretch shows every code: the check above compared more than constant columns
    assert {0, 1, 2} <= set(np.unique(a["q_torque_FL"]))
    assert {0, 1} <= set(np.unique(a["q_vx"]))
    assert "valid" in a  # kept for the readers that use it


def test_units_are_stated_for_every_column(replay):
    doc = json.loads((replay / "estimates.units.json").read_text())
    with (replay / "estimates.csv").open() as f:
        head = next(csv.reader(f))
    cols = doc["columns"]
    assert list(cols) == head  # every column, in the CSV's order
    assert all(cols[c]["unit"] for c in head)
    units = {c: cols[c]["unit"] for c in head}
    assert units["t"] == "s" and units["est_vx"] == "m/s" and units["est_yaw_rate"] == "rad/s"
    assert units["est_sideslip"] == units["est_yaw"] == "rad"
    assert units["est_torque_FL"] == "N m" and units["est_fz_RR"] == "N"
    assert units["ref_speed"] == "m/s" and units["ref_throttle"] == "%"
    assert units["q_vx"] == "code" and doc["quality_codes"] == {
        "0": "VALID", "1": "DEGRADED", "2": "INVALID"}  # fmt: skip


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in folder.iterdir() if p.is_file()}  # fmt: skip


def test_report_of_a_replay_folder(replay, capsys):
    before = _digests(replay)
    assert main(["report", str(replay), "--no-progress"]) == 0
    assert "wrote 6 figures" in capsys.readouterr().out
    rep = replay / "report"  # the default: RUN/report; the replay's own files untouched
    assert _digests(replay) == before
    for stem in ("speeds", "angles", "wheels", "references", "inputs", "quality"):
        assert (rep / "figures" / f"{stem}.png").stat().st_size > 10_000, stem
    md = (rep / "report.md").read_text()
    assert "No truth comparison" in md and "## Inputs seen in the log" in md
    assert "ID_D4 (0xD4) | ws_fl, ws_fr, ws_rl, ws_rr | 1000 | 50 | no" in md
    doc = json.loads((rep / "report.json").read_text())
    assert doc["truth"] is False and doc["metrics"] is None
    a = _table(replay)
    for k in EST_KEYS:
        q = a[f"q_{k}"]
        want = {n: float(np.mean(q == c)) for c, n in enumerate(("valid", "degraded", "invalid"))}
        assert doc["quality_share"][k] == pytest.approx(want), k
        row = f"| est_{k} | " + " | ".join(f"{100 * want[n]:.1f}" for n in want) + " |"
        assert row in md
    assert "data:image/png;base64," in (rep / "report.html").read_text()
