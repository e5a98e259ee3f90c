"""vecu campaign on a real LocalCluster: every row once, equal to vecu run, a killed worker
changes nothing, a resumed campaign runs only what is missing.

No claim rests on how dask happens to schedule: where a test needs a worker to hold a run
(both workers busy at once; a worker killed with a run in flight), the runs on that worker
wait at a gate the test opens (``_gate``: a file the test writes, on the worker's side a
``tools.campaign.cell._sweep_row`` that waits for it, put in place with ``client.run`` and
taken out again in ``finally``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shlex
import signal
import threading
import time
from pathlib import Path

from tests.campaign.conftest import by_value, write_spec
from vecu.tools.campaign.cell import run_cell
from vecu.tools.campaign.engine import execute
from vecu.tools.campaign.spec import load_spec
from vecu.tools.campaign.store import ResultStore, read_rows
from vecu.tools.cli import main

SPEC = """
name = "t"
duration = 1.0
[sweep]
scenarios = ["paper_braking_in_turn", "step_steer"]
models = ["twotrack"]
modes = ["ekf", "paper"]
seeds = [0, 1, 2]
"""
# wall-clock figures: not part of what a run computes
TIMING = ("ecu_cycle_median_us", "ecu_cycle_p99_us", "wall_s", "cpu_s", "worker")
GATE_S = 300.0  # [s] a gated run waits at most this long (a failed test does not hang them)


def _by_value():
    return by_value(__name__)


def _gate(gate: str) -> None:
    """On a worker (``client.run``): each run first says it started (a file ``started-PID-RUN``
    in ``gate``), then waits until the file ``open`` is there."""
    from vecu.tools.campaign import cell

    real = getattr(cell, "_ungated_sweep_row", cell._sweep_row)

    def gated(c):
        folder = Path(gate)
        (folder / f"started-{os.getpid()}-{c.run_id}").touch()
        t_end = time.monotonic() + GATE_S
        while not (folder / "open").exists() and time.monotonic() < t_end:
            time.sleep(0.02)
        return real(c)

    cell._ungated_sweep_row = real
    cell._sweep_row = gated


def _ungate() -> None:
    from vecu.tools.campaign import cell

    if hasattr(cell, "_ungated_sweep_row"):
        cell._sweep_row = cell._ungated_sweep_row
        del cell._ungated_sweep_row


def _started(gate: Path) -> dict[int, str]:
    """Worker pid -> a run it started at the gate."""
    return {int(p.name.split("-")[1]): p.name.split("-", 2)[2] for p in gate.glob("started-*")}


def _when(cond, timeout: float = 120.0) -> bool:
    t_end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > t_end:
            return False
        time.sleep(0.05)
    return True


def _two_workers(client) -> dict[str, int]:
    """Address -> pid of the cluster's two workers (a killed one's restart waited for)."""
    client.wait_for_workers(2, timeout=120)
    pids = client.run(os.getpid)
    assert len(pids) == 2, pids
    return pids


def _same(a, b) -> bool:
    nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return a == b or nan


def _vecu_run(line: str, out) -> dict:
    argv = [*shlex.split(line)[1:], "--json", "--no-report", "--no-progress", "--out", str(out)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


def test_every_row_once_and_as_vecu_run(client, tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC))
    assert len(spec.cells) == 12
    store = ResultStore(tmp_path)
    pids = _two_workers(client)
    gate = tmp_path / "gate"
    gate.mkdir()
    # each worker's runs wait until both have one in hand: both workers run cells, whatever
    # the scheduler would have done with a fast one and a slow one
    opener = threading.Thread(
        target=lambda: (_when(lambda: len(_started(gate)) == 2), (gate / "open").touch())
    )
    with _by_value():
        client.run(_gate, str(gate))
        try:
            opener.start()
            out = execute(client, spec.cells, store)
        finally:
            (gate / "open").touch()
            opener.join()
            client.run(_ungate)
    assert set(_started(gate)) == set(pids.values()), (_started(gate), pids)
    assert (out.ran, out.skipped, out.failed, out.errors) == (12, 0, [], 0)
    rows = read_rows(tmp_path / "results.parquet")
    assert sorted(r["run_id"] for r in rows) == sorted(c.run_id for c in spec.cells)
    host = rows[0]["worker"].split(":")[0]
    assert {r["worker"] for r in rows} == {f"{host}:{p}" for p in pids.values()}  # both ran
    for r in rows[:4] + rows[-2:]:  # the vecu run line of the row gives the same figures
        doc = _vecu_run(r["rerun"], tmp_path / f"run-{r['run_id']}")
        metrics = {k: v for k, v in doc["metrics"].items() if k not in TIMING}
        assert metrics, r["rerun"]
        for k, v in metrics.items():
            assert _same(r[k], float("nan") if v is None else v), (k, r[k], v, r["rerun"])
        for k, v in doc["counters"].items():
            if isinstance(v, int) and not k.endswith("step_ns"):
                assert r[f"c_{k}"] == v, k


def test_resume_runs_only_what_is_missing(client, tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC))
    first = execute(client, spec.cells[:5], ResultStore(tmp_path))
    assert first.ran == 5
    before = {r["run_id"]: r for r in read_rows(tmp_path / "results.parquet")}
    again = execute(client, spec.cells, ResultStore(tmp_path))
    assert (again.skipped, again.ran) == (5, 7)
    rows = read_rows(tmp_path / "results.parquet")
    assert len(rows) == 12 and len({r["run_id"] for r in rows}) == 12
    for r in rows:  # the first five were not run again (same wall time, same worker)
        old = before.get(r["run_id"])
        if old is not None:
            assert (r["wall_s"], r["worker"]) == (old["wall_s"], old["worker"])
    assert execute(client, spec.cells, ResultStore(tmp_path)).ran == 0


def test_killed_worker_changes_nothing(client, tmp_path):
    body = SPEC.replace("duration = 1.0", "duration = 6.0").replace("[0, 1, 2]", "[0, 1, 2, 3]")
    spec = load_spec(write_spec(tmp_path / "s.toml", body))
    cells = spec.cells  # 16 runs of ~0.1 s each
    store = ResultStore(tmp_path)
    pids = _two_workers(client)
    victim_addr, victim = sorted(pids.items())[0]
    gate = tmp_path / "gate"
    gate.mkdir()
    killed: dict = {}

    def kill_in_flight() -> None:
        # the victim's first run waits at the gate (never opened for it): in flight for sure
        if _when(lambda: victim in _started(gate)):
            killed["run_id"] = _started(gate)[victim]
            os.kill(victim, signal.SIGKILL)

    killer = threading.Thread(target=kill_in_flight)
    with _by_value():
        client.run(_gate, str(gate), workers=[victim_addr])  # the other worker runs ungated
        try:
            killer.start()
            out = execute(client, cells, store)
        finally:
            (gate / "open").touch()
            killer.join()
            if not killed:  # else its restart, a new process, was never gated
                client.run(_ungate, workers=[victim_addr])
    assert killed, f"the gated worker never started a run: {_started(gate)}"
    assert out.failed == [] and out.ran == len(cells)
    rows = read_rows(tmp_path / "results.parquet")
    assert sorted(r["run_id"] for r in rows) == sorted(c.run_id for c in cells)
    held = next(r for r in rows if r["run_id"] == killed["run_id"])
    assert not held["worker"].endswith(f":{victim}")  # the killed worker's run was done again
    assert all(not r["worker"].endswith(f":{victim}") for r in rows)  # it finished none
    ref = {c.run_id: run_cell(c) for c in cells[::5]}  # the same runs, alone
    ref[killed["run_id"]] = run_cell(next(c for c in cells if c.run_id == killed["run_id"]))
    for r in rows:
        if r["run_id"] in ref:
            for k, v in ref[r["run_id"]].items():
                if k not in TIMING:
                    assert _same(r.get(k), v), k
    _two_workers(client)  # the nanny restarted the worker for the next test
