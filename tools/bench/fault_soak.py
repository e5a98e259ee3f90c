"""Soak in lockstep: plant + ECU for >= 1e6 input frames through the fault bus.

    python -m vecu.tools.bench.fault_soak --frames 1e6 --workers 2 --out soak.json   # CI size
    python -m vecu.tools.bench.fault_soak --frames 2e7 --out nightly.json             # nightly

Each worker process drives ``EmbeddedRun`` (two-track plant, realistic sensors, no truth
frames) through every shipped scenario in turn, a new sensor seed per round, with the
ECU's bus wrapped in ``FaultBus("drop=<loss>; corrupt=<corruption>")`` (one bit flipped
per corrupted frame), until its share of input frames has gone through the fault bus.
It returns, summed over its runs: frames, injected faults on the input IDs, the ECU's
E2E verdict counters, its reaction counters, the worst metric of every run (scored only
where the ECU sent its estimates as valid), and its resident memory after the first
round and at the end (growth = end - first round, so compiling and caches are excluded).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from vecu.ecu.com import e2e

INPUT_IDS = (0x0A0, 0x0A1, 0x0B0, 0x0C0)
FRAMES_PER_CYCLE = 4  # input frames per 10 ms cycle (truth frames off)
WORST_KEYS = (
    "vx_max_abs_err",
    "vy_max_abs_err",
    "yaw_rate_max_abs_err",
    "sideslip_max_abs_err_deg",
    "fz_max_abs_err_daN",
    "torque_rms_err",
)
E2E_FIELDS = {
    "ok": e2e.RX_N_OK,
    "repeated": e2e.RX_N_REPEATED,
    "wrong_sequence": e2e.RX_N_WRONGSEQUENCE,
    "some_lost": e2e.RX_N_OKSOMELOST,
    "crc_error": e2e.RX_N_ERROR,
    "bad_length": e2e.RX_N_BAD_LENGTH,
    "out_of_range": e2e.RX_N_OUT_OF_RANGE,
    "accepted": e2e.RX_N_ACCEPTED,
}
REACTIONS = (
    "cycles",
    "invalid_cycles",
    "nonfinite",
    "quant_violations",
    "tx_errors",
    "stage_overflow",
    "babbling_cycles",
    "time_jumps",
)


def rss_bytes() -> int:
    """Resident set size of this process [bytes] (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return 0


def soak_worker(frames: int, seed0: int, loss: float, corruption: float) -> dict:
    """One worker's share (module docstring); returns its sums."""
    from vecu.plant import scenarios
    from vecu.tools.buses.fault import FaultBus
    from vecu.tools.buses.pipe import pipe
    from vecu.tools.rig.embedded import EmbeddedRun

    names = scenarios.names()
    out: dict = {
        "runs": 0,
        "frames_in": 0,
        "input_frames_in": 0,
        "drop": 0,
        "corrupt": 0,
        "e2e": dict.fromkeys(E2E_FIELDS, 0),
        "reactions": dict.fromkeys(REACTIONS, 0),
        "worst": dict.fromkeys(WORST_KEYS, 0.0),
        "valid_fraction_min": 1.0,
        "sim_s": 0.0,
    }
    t0 = time.perf_counter()
    rss_first = None
    k = 0
    while out["input_frames_in"] < frames:
        name = names[k % len(names)]
        seed = seed0 + k
        spec = f"seed={seed}; drop={loss}; corrupt={corruption}"
        tx_end, rx_end = pipe()
        fb = FaultBus(rx_end, spec)
        run = EmbeddedRun(
            name, model="twotrack", seed=seed, truth=False, bus_wrapper=lambda _, fb=fb: fb
        )
        # the plant's frames go through the copy-free pipe instead of the virtual bus
        # (which deep-copies every frame for every receiver: most of the time of a soak)
        run.broadcaster.bus = tx_end
        res = run.run()
        out["runs"] += 1
        out["sim_s"] += res.sim_s
        out["frames_in"] += fb.frames_in
        out["input_frames_in"] += fb.frames_in  # no truth frames: every frame is an input
        for fid in INPUT_IDS:
            out["drop"] += fb.injected_by_id[("drop", fid)]
            out["corrupt"] += fb.injected_by_id[("corrupt", fid)]
        for row in res.counters["e2e"].values():
            for key, idx in E2E_FIELDS.items():
                out["e2e"][key] += row[idx]
        for key in REACTIONS:
            out["reactions"][key] += res.counters[key]
        for key in WORST_KEYS:
            v = res.metrics.get(key, math.nan)
            out["worst"][key] = max(out["worst"][key], v) if math.isfinite(v) else math.inf
        out["valid_fraction_min"] = min(out["valid_fraction_min"], res.metrics["valid_fraction"])
        k += 1
        if k == len(names):
            rss_first = rss_bytes()
    out["rss_first"] = rss_first if rss_first is not None else rss_bytes()
    out["rss_end"] = rss_bytes()
    out["wall_s"] = time.perf_counter() - t0
    return out


def _merge(parts: list[dict]) -> dict:
    total: dict = {
        "workers": len(parts),
        "runs": sum(p["runs"] for p in parts),
        "frames_in": sum(p["frames_in"] for p in parts),
        "input_frames_in": sum(p["input_frames_in"] for p in parts),
        "drop": sum(p["drop"] for p in parts),
        "corrupt": sum(p["corrupt"] for p in parts),
        "sim_s": sum(p["sim_s"] for p in parts),
        "e2e": {k: sum(p["e2e"][k] for p in parts) for k in E2E_FIELDS},
        "reactions": {k: sum(p["reactions"][k] for p in parts) for k in REACTIONS},
        "worst": {k: max(p["worst"][k] for p in parts) for k in WORST_KEYS},
        "valid_fraction_min": min(p["valid_fraction_min"] for p in parts),
        "rss_growth_bytes": max(p["rss_end"] - p["rss_first"] for p in parts),
        "worker_wall_s": max(p["wall_s"] for p in parts),
    }
    n = total["input_frames_in"]
    total["drop_rate"] = total["drop"] / n if n else 0.0
    total["corrupt_rate"] = total["corrupt"] / n if n else 0.0
    return total


def run_soak(
    frames: int = 1_000_000,
    workers: int = 2,
    loss: float = 0.01,
    corruption: float = 0.01,
    seed: int = 0,
) -> dict:
    """Soak ``frames`` input frames split over ``workers`` processes; the merged sums."""
    share = math.ceil(frames / workers)
    if workers == 1:
        return _merge([soak_worker(share, seed, loss, corruption)])
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        futures = [
            pool.submit(soak_worker, share, seed + 100_000 * w, loss, corruption)
            for w in range(workers)
        ]
        return _merge([f.result() for f in futures])


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=float, default=1e6, help="input frames (default 1e6)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--loss", type=float, default=0.01)
    ap.add_argument("--corruption", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="write the result as JSON here")
    a = ap.parse_args(argv)
    result = run_soak(int(a.frames), a.workers, a.loss, a.corruption, a.seed)
    if a.out:
        a.out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    import pprint

    pprint.pprint(main())
