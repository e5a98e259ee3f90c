"""The results file (atomic, no double count), the spec (runs, ids, draws) and --vary."""

from __future__ import annotations

import dataclasses

import pyarrow.parquet as pq
import pytest

from tests.campaign.conftest import write_spec
from vecu.common.errors import ConfigError
from vecu.plant.models.multibody import mb_parameters
from vecu.plant.variation import Variation
from vecu.tools.campaign.spec import load_spec
from vecu.tools.campaign.store import ResultStore, read_rows
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.vary import parse_vary

SPREAD = """
duration = 1.0
[sweep]
scenarios = ["step_steer", "paper_braking_in_turn"]
models = ["twotrack"]
modes = ["paper"]
seeds = [0, 1]
[spread]
samples = 3
seed = 4
mass = 0.1
cg_height = {normal = 0.05}
gyro_offset = 0.3
"""


def test_store_never_counts_twice_and_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    st = ResultStore(tmp_path)
    assert st.add({"run_id": "a", "x": 1.0, "kind": "run"})
    assert not st.add({"run_id": "a", "x": 2.0, "kind": "run"})  # the same run again
    st.add({"run_id": "b", "x": 3, "y": "z"})
    st.flush()
    assert [r["x"] for r in read_rows(tmp_path / "results.parquet")] == [1.0, 3.0]
    before = (tmp_path / "results.parquet").read_bytes()

    def broken(table, where, **_):
        with open(where, "wb") as f:
            f.write(b"PAR1 half a file")
        raise OSError("disk full")

    st.add({"run_id": "c", "x": 4.0})
    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(OSError):
        st.flush()
    assert (tmp_path / "results.parquet").read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.parquet"]  # no temporary left
    monkeypatch.undo()
    assert ResultStore(tmp_path).done == {"a", "b"}


def test_spread_draws_are_reproducible_and_the_same_car_everywhere(tmp_path):
    a = load_spec(write_spec(tmp_path / "a.toml", SPREAD))
    b = load_spec(write_spec(tmp_path / "b.toml", SPREAD))
    assert len(a.cells) == 2 * 2 * 3
    assert [c.run_id for c in a.cells] == [c.run_id for c in b.cells]
    by_sample = {}
    for c in a.cells:
        by_sample.setdefault(c.sample, set()).add(c.vary)
    assert sorted(by_sample) == [0, 1, 2]
    assert all(len(v) == 1 for v in by_sample.values())  # draw i: one car for every cell
    assert len({next(iter(v)) for v in by_sample.values()}) == 3
    vary = parse_vary(a.cells[0].vary)
    assert 0.9 <= vary.plant.mass <= 1.1 and abs(vary.offsets["gyro_offset"]) <= 0.3
    other = load_spec(write_spec(tmp_path / "c.toml", SPREAD.replace("seed = 4", "seed = 5")))
    assert other.cells[0].vary != a.cells[0].vary


@pytest.mark.parametrize(
    ("body", "says"),
    [
        ("[sweep]\nscenarios = ['step_steer']\nmodel = ['mb']\n", "unknown key sweep.'model'"),
        ("[sweep]\nscenarios = ['step_steer']\nmodes = ['kalman']\n", "'kalman' is not one of"),
        ("[sweep]\nscenarios = ['nope']\n", "nope"),
        ("[sweep]\nscenarios = ['step_steer']\nseeds = [0, 0]\n", "the same"),
        ("[sweep]\nscenarios = ['step_steer']\n[spread]\nsamples = 50\nmass = 9.0\n", "mass"),
        ("[fleet]\nlogs = 'nothing/*.log'\n", "no log matches"),
        ("name = 'x'\n", "needs a [sweep]"),
    ],
)
def test_spec_mistakes_are_one_sentence(tmp_path, body, says):
    with pytest.raises((ConfigError, UserError)) as exc:
        load_spec(write_spec(tmp_path / "bad.toml", body))
    assert says in str(exc.value) and "\n" not in str(exc.value)


def test_variation_changes_the_plant_car_only():
    p = mb_parameters(2)
    v = Variation(mass=1.1, cg_height=0.9, friction=0.8, tire_stiffness=1.2)
    q = v.apply_mb(p)
    assert q.m_s == pytest.approx(1.1 * p.m_s) and q.m == pytest.approx(q.m_s + p.m_uf + p.m_ur)
    assert q.h_s == pytest.approx(0.9 * p.h_s)
    assert q.tire.p_dy1 == pytest.approx(0.8 * p.tire.p_dy1)
    assert q.tire.p_kx1 == pytest.approx(1.2 * p.tire.p_kx1)
    assert mb_parameters(2).m_s == p.m_s and p.tire.p_dy1 != q.tire.p_dy1  # the cache is intact
    assert Variation().apply_mb(p) is p
    with pytest.raises(ConfigError):
        parse_vary("mass=1.1; wings=2")
    assert dataclasses.astuple(parse_vary("mass=1.25; friction=0.5").plant)[:3] == (1.25, 1.0, 0.5)


def test_every_shipped_example_spec_loads_with_the_runs_it_promises():
    """The examples' headers state their run counts (the false-alarm figures of
    docs/FALSE_ALARMS.md come from false_alarms.toml's 288)."""
    from pathlib import Path

    examples = Path(__file__).parents[2] / "tools" / "campaign" / "examples"
    specs = [p for p in sorted(examples.glob("*.toml")) if p.stem != "sensor_fault"]  # (sensors)
    counts = {p.stem: len(load_spec(p).cells) for p in specs}
    assert counts["false_alarms"] == 288 and counts["demo"] == 48
    fa = load_spec(examples / "false_alarms.toml").cells
    assert {c.model for c in fa} == {"mb"} and {c.vehicle for c in fa} == {1, 2}
    assert not any(c.faults for c in fa), "fault-free runs only"
