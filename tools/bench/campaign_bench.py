"""Campaign benchmark: per-run lockstep speed on both plants and campaign throughput.

Per run: the paper's scenario (10 s), plant + sensors + ECU (the vehicle's default mode) in
lockstep, no log, as a campaign runs it, on python-can's ``virtual`` bus (what ``vecu run``
uses) and on the copy-free lockstep bus (``tools.lockstep_bus``, what ``vecu campaign``
uses); simulated seconds per wall second, median of ``repeats``. Targets (issue 15): >= 50x
on the two-track plant, >= 5x on the multi-body plant, ECU included.

Throughput: a campaign of ``runs`` two-track runs (the paper's scenario, 10 s each) on a local
dask cluster of 1 and of 2 worker processes; runs per second of the submission loop. The
cluster's start and each worker's first run (imports, numba kernels loaded from the cache) are
timed apart: a worker pays them once and then runs many cells. The serial figure is the same
cells run one after the other in this process. On 2 cores, 2 workers should come near 2x.

    python -m tools.bench.campaign_bench docs/campaign.json
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from tools.campaign.engine import close_client, execute, open_client
from tools.campaign.spec import Cell
from tools.campaign.store import ResultStore
from tools.embedded import EmbeddedRun
from tools.fileio import json_text
from tools.modes import resolve_mode

SCENARIO = "paper_braking_in_turn"
TARGETS = {"twotrack": 50.0, "mb": 5.0}
RUNS = 60


def per_run(model: str, bus: str, repeats: int) -> dict:
    mode = resolve_mode("auto", "cr_vehicle2")
    EmbeddedRun(SCENARIO, model=model, duration=0.2, mode=mode, bus=bus).run()  # warm-up
    ratios = []
    for _ in range(repeats):
        run = EmbeddedRun(SCENARIO, model=model, mode=mode, bus=bus)
        t0 = time.perf_counter()
        res = run.run()
        ratios.append(res.sim_s / (time.perf_counter() - t0))
    return {"x_real_time_median": statistics.median(ratios), "x_real_time_all": ratios,
            "sim_s": res.sim_s}  # fmt: skip


def _cells(runs: int) -> list[Cell]:
    return [Cell(scenario=SCENARIO, model="twotrack", mode="ekf", seed=s) for s in range(runs)]


def _warm_worker() -> None:
    EmbeddedRun(SCENARIO, model="twotrack", duration=0.1, bus="lockstep").run()


def serial(runs: int) -> dict:
    from tools.campaign.cell import run_cell

    _warm_worker()
    t0 = time.perf_counter()
    for c in _cells(runs):
        run_cell(c)
    wall = time.perf_counter() - t0
    return {"runs": runs, "wall_s": wall, "runs_per_s": runs / wall}


def throughput(workers: int, runs: int) -> dict:
    cells = _cells(runs)
    t0 = time.perf_counter()
    client = open_client(workers=workers)
    client.wait_for_workers(workers, timeout=60)
    start_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    client.run(_warm_worker)
    warm_s = time.perf_counter() - t0
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = execute(client, cells, ResultStore(Path(tmp)))
    finally:
        close_client(client)
    return {"workers": workers, "runs": out.ran, "wall_s": out.wall_s,
            "runs_per_s": out.ran / out.wall_s, "cluster_start_s": start_s,
            "worker_warm_up_s": warm_s}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out_path = Path(argv[0]) if argv else None
    doc: dict = {"per_run": {}, "targets_x_real_time": TARGETS}
    for model, repeats in (("twotrack", 5), ("mb", 2)):
        for bus in ("virtual", "lockstep"):
            r = per_run(model, bus, repeats)
            doc["per_run"][f"{model}/{bus}"] = r
            print(f"{model:8s} {bus:8s} {r['x_real_time_median']:6.1f}x real time", flush=True)
    doc["serial_in_process"] = serial(RUNS)
    doc["throughput"] = [throughput(w, RUNS) for w in (1, 2)]
    one, two = doc["throughput"]
    doc["speedup_2_workers"] = two["runs_per_s"] / one["runs_per_s"]
    for t in doc["throughput"]:
        print(f"{t['workers']} worker(s): {t['runs_per_s']:.2f} runs/s "
              f"(cluster start {t['cluster_start_s']:.1f} s)")  # fmt: skip
    print(f"serial in process: {doc['serial_in_process']['runs_per_s']:.2f} runs/s")
    print(f"2 workers / 1 worker: {doc['speedup_2_workers']:.2f}x")
    if out_path is not None:
        out_path.write_text(json_text(doc))
    else:
        print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
