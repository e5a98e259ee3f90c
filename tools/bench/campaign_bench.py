"""Campaign benchmark: per-run lockstep speed on both plants and campaign throughput.

Per run: the paper's scenario (10 s), plant + sensors + ECU (the vehicle's default mode) in
lockstep, no log, as a campaign runs it, on python-can's ``virtual`` bus (what ``vecu run``
uses) and on the copy-free lockstep bus (``tools.buses.lockstep``, what ``vecu campaign``
uses); simulated seconds per wall second (and per CPU second), median of ``repeats``.
Targets (issue 15): >= 50x on the two-track plant, >= 5x on the multi-body plant, ECU
included.

Throughput: campaigns of ``RUNS`` two-track runs (the paper's scenario, 10 s each) on a local
dask cluster of 1 and of 2 worker processes, alternated (1, 2, 1, 2, ...: a load that comes
and goes hits both alike); runs per second of the submission loop, and for each pair the
2-worker / 1-worker ratio. The cluster's start and each worker's first run (imports, numba
kernels from the cache) are timed apart. Each phase also says where the time went:
    run_wall_s / run_cpu_s   median wall and CPU time of a run inside the worker (the row's
                             wall_s, cpu_s): CPU below wall = the worker waited for a core
    worker_idle_s            per worker, the gaps between one task's end and the next's
                             start (dask's task stream): the scheduler's share
    main_cpu_cores           CPU of this process (client, scheduler, result store) / wall
    store_flush_s            time in ResultStore.flush (the Parquet rewrites)
    worker_threads           OS threads of a worker process, and its BLAS/OpenMP settings
    others_cores             CPU used meanwhile by processes not ours (/proc/stat busy time
                             less ours), in cores: the machine's other load
The box this runs on is shared: a 2-worker phase beside one busy core of another job can only
reach ~1x. The JSON keeps every phase, so each ratio is read with its load.

    python -m vecu.tools.bench.campaign_bench docs/campaign.json
"""

from __future__ import annotations

import itertools
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from vecu.tools.campaign.engine import close_client, execute, open_client
from vecu.tools.campaign.spec import Cell
from vecu.tools.campaign.store import ResultStore
from vecu.tools.cli.fileio import json_text
from vecu.tools.cli.modes import resolve_mode
from vecu.tools.rig.embedded import EmbeddedRun

SCENARIO = "paper_braking_in_turn"
TARGETS = {"twotrack": 50.0, "mb": 5.0}
RUNS = 40
ROUNDS = (1, 2, 1, 2, 1, 2)


def _busy_s() -> float | None:
    """CPU seconds the whole machine has been busy (all cores; None off Linux)."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except OSError:
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = (int(x) for x in fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def _load() -> dict:
    return {"loadavg_1min": os.getloadavg()[0], "cpus": os.cpu_count()}


def per_run(model: str, bus: str, repeats: int) -> dict:
    mode = resolve_mode("auto", "cr_vehicle2")
    EmbeddedRun(SCENARIO, model=model, duration=0.2, mode=mode, bus=bus).run()  # warm-up
    ratios, cpu_ratios = [], []
    for _ in range(repeats):
        run = EmbeddedRun(SCENARIO, model=model, mode=mode, bus=bus)
        t0, c0 = time.perf_counter(), time.process_time()
        res = run.run()
        ratios.append(res.sim_s / (time.perf_counter() - t0))
        cpu_ratios.append(res.sim_s / (time.process_time() - c0))
    return {"x_real_time_median": statistics.median(ratios), "x_real_time_all": ratios,
            "x_real_time_per_cpu_s_median": statistics.median(cpu_ratios),
            "sim_s": res.sim_s, **_load()}  # fmt: skip


def _cells(runs: int) -> list[Cell]:
    return [Cell(scenario=SCENARIO, model="twotrack", mode="ekf", seed=s) for s in range(runs)]


def _warm_worker() -> None:
    EmbeddedRun(SCENARIO, model="twotrack", duration=0.1, bus="lockstep").run()


def _worker_state() -> dict:
    status = Path("/proc/self/status").read_text() if Path("/proc/self/status").exists() else ""
    threads = [int(ln.split()[1]) for ln in status.splitlines() if ln.startswith("Threads:")]
    env = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
    return {"cpu_s": time.process_time(), "threads": threads[0] if threads else None,
            "env": {k: os.environ.get(k) for k in env}}  # fmt: skip


def serial(runs: int) -> dict:
    from vecu.tools.campaign.cell import run_cell

    _warm_worker()
    t0 = time.perf_counter()
    rows = [run_cell(c) for c in _cells(runs)]
    wall = time.perf_counter() - t0
    return {"runs": runs, "wall_s": wall, "runs_per_s": runs / wall,
            "run_cpu_s": statistics.median(r["cpu_s"] for r in rows), **_load()}  # fmt: skip


class _TimedStore(ResultStore):
    flush_s = 0.0

    def flush(self) -> None:
        t0 = time.perf_counter()
        super().flush()
        self.flush_s += time.perf_counter() - t0


def _idle_gaps(stream: list[dict]) -> list[float]:
    """Per worker, the time between one task's compute end and the next one's start [s]."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for t in stream:
        for ss in t.get("startstops", ()):
            if ss.get("action") == "compute":
                spans.setdefault(t["worker"], []).append((ss["start"], ss["stop"]))
    gaps = []
    for s in spans.values():
        s.sort()
        gaps += [b[0] - a[1] for a, b in itertools.pairwise(s)]
    return gaps


def throughput(workers: int, runs: int) -> dict:
    from dask.distributed import get_task_stream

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
            store = _TimedStore(Path(tmp))
            before = client.run(_worker_state)
            busy0, main0, w0 = _busy_s(), time.process_time(), time.perf_counter()
            with get_task_stream(client) as ts:
                out = execute(client, cells, store)
            wall = time.perf_counter() - w0
            busy1, main1 = _busy_s(), time.process_time()
            after = client.run(_worker_state)
            rows = list(store.rows.values())
            stream = ts.data
    finally:
        close_client(client)
    workers_cpu = sum(after[a]["cpu_s"] - before[a]["cpu_s"] for a in after if a in before)
    ours = (main1 - main0) + workers_cpu
    others = (busy1 - busy0 - ours) / wall if busy0 is not None and busy1 is not None else None
    gaps = _idle_gaps(stream)
    state = next(iter(after.values()))
    return {
        "workers": workers, "runs": out.ran, "wall_s": wall, "runs_per_s": out.ran / wall,
        "cluster_start_s": start_s, "worker_warm_up_s": warm_s,
        "run_wall_s": statistics.median(r["wall_s"] for r in rows),
        "run_cpu_s": statistics.median(r["cpu_s"] for r in rows),
        "workers_cpu_cores": workers_cpu / wall,
        "worker_idle_s": {"median": statistics.median(gaps) if gaps else 0.0,
                          "max": max(gaps, default=0.0), "total": sum(gaps)},
        "main_cpu_cores": (main1 - main0) / wall,
        "store_flush_s": store.flush_s,
        "worker_threads": state["threads"], "worker_env": state["env"],
        "others_cores": others, **_load(),
    }  # fmt: skip


def _pairs(phases: list[dict]) -> list[dict]:
    out = []
    for one, two in zip(phases[::2], phases[1::2], strict=False):
        out.append({"speedup": two["runs_per_s"] / one["runs_per_s"],
                    "others_cores_1w": one["others_cores"],
                    "others_cores_2w": two["others_cores"]})  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out_path = Path(argv[0]) if argv else None
    doc: dict = {"per_run": {}, "targets_x_real_time": TARGETS}
    for model, repeats in (("twotrack", 5), ("mb", 2)):
        for bus in ("virtual", "lockstep"):
            r = per_run(model, bus, repeats)
            doc["per_run"][f"{model}/{bus}"] = r
            cpu = r["x_real_time_per_cpu_s_median"]
            print(f"{model:8s} {bus:8s} {r['x_real_time_median']:6.1f}x real time "
                  f"({cpu:.1f}x per CPU second)", flush=True)  # fmt: skip
    doc["serial_in_process"] = serial(RUNS)
    phases = []
    for w in ROUNDS:
        t = throughput(w, RUNS)
        phases.append(t)
        print(f"{w} worker(s): {t['runs_per_s']:.2f} runs/s, run {t['run_wall_s']:.3f} s wall "
              f"/ {t['run_cpu_s']:.3f} s CPU, main {t['main_cpu_cores']:.2f} cores, "
              f"other jobs {t['others_cores']:.2f} cores", flush=True)  # fmt: skip
    doc["throughput"] = phases
    doc["pairs"] = _pairs(phases)
    doc["speedup_2_workers_median"] = statistics.median(p["speedup"] for p in doc["pairs"])
    print(f"serial in process: {doc['serial_in_process']['runs_per_s']:.2f} runs/s")
    print("2 workers / 1 worker per pair: "
          + ", ".join(f"{p['speedup']:.2f}x" for p in doc["pairs"]))  # fmt: skip
    if out_path is not None:
        out_path.write_text(json_text(doc))
    else:
        print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
