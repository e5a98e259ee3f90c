"""End-to-end latency: last input frame of a period -> last output frame of the cycle using it.

In process (``in_process``), python-can's virtual bus, the ECU cycle run right after the
input arrives (no phase wait): a plant bus sends the 4 input frames of a period; t_in =
``perf_counter_ns`` after the last send (the virtual bus delivers within ``send``);
``ecu.step`` runs at once; t_tx = ``perf_counter_ns`` when the last output frame
(ECU_STATUS, sent last) has been handed to the bus (a frame listener); the listener's
``recv`` of it gives t_rx. Figures: ``e2e`` = t_tx - t_in, ``e2e_rx`` = t_rx - t_in, and
``processing`` = the ECU's own ``last_step_ns`` (drain -> compute -> last TX).

Across processes (``cross_process``) on ``udp_multicast`` in a throw-away network namespace
(loopback multicast; needs the right to run ``ip netns add``): a stimulus process and an ECU
process (``ObserverEcu`` + ``run_realtime``, what ``vecu ecu`` runs, plus a per-cycle record).
The stimulus sends the 4 input frames every 10 ms and records B_k = ``monotonic_ns`` after
the last send, and the arrival A of every ECU_STATUS (the bus's kernel receive stamp moved
onto the monotonic clock, as ``tools.hil.rig.Recording.arrival_ns``); the ECU records for
each cycle its start S_n (the ``monotonic_ns`` it was run at), its processing time P_n
(``last_step_ns``), the CYCLE_COUNTER it sent and whether it took input frames.
CLOCK_MONOTONIC is one clock for all processes of a host, so the two records combine: the
cycle that used period k is the first one after B_k that took frames, and
    raw_response = A_n - B_k   (what an outside observer sees)
    phase_wait   = S_n - B_k   (0 .. 10 ms: the two nodes are not synchronised)
    processing   = P_n         (cycle start -> last TX, inside the ECU)
    delivery     = A_n - (S_n + P_n)  (the bus and the receiving process)
    e2e          = phase_wait + processing (arrival of the last input -> last TX)

    python -m vecu.tools.bench.latency OUT.json [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import can
import numpy as np

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.bench.timing import stats
from vecu.tools.bench.virtual_rig import virtual_rig
from vecu.tools.buses.netns import NetNs, rt_prefix
from vecu.tools.rig.inputframes import InputFrames

GROUP = "239.74.163.21"
STATUS_ID = 0x320


def in_process(cycles: int = 3000) -> dict:
    with virtual_rig("latency") as rig:
        ecu, frames, plant = rig.ecu, rig.frames, rig.plant
        clock = time.perf_counter_ns
        t_tx = [0]

        def on_tx(msg, _clock=clock, _t=t_tx):
            if msg.arbitration_id == STATUS_ID:
                _t[0] = _clock()

        ecu.frame_listeners.append(on_tx)
        e2e = np.empty(cycles, dtype=np.int64)
        e2e_rx = np.empty(cycles, dtype=np.int64)
        proc = np.empty(cycles, dtype=np.int64)
        for k in range(cycles):
            frames.send(plant)
            t_in = clock()
            ecu.step(k * ECU_CYCLE_NS)
            t_rx = 0
            for _ in range(16):
                msg = plant.recv(0.0)
                if msg is None:
                    break
                if msg.arbitration_id == STATUS_ID:
                    t_rx = clock()
            e2e[k], e2e_rx[k], proc[k] = t_tx[0] - t_in, t_rx - t_in, ecu.last_step_ns
        skip = min(100, cycles // 10)
        return {
            "bus": "virtual (in process)",
            "e2e": stats(e2e[skip:]),
            "e2e_rx": stats(e2e_rx[skip:]),
            "processing": stats(proc[skip:]),
        }


# --- across processes ---------------------------------------------------------------------
def _open(channel: str) -> can.BusABC:
    return can.Bus(interface="udp_multicast", channel=channel)


def _ecu_child(channel: str, duration_s: float, out: str) -> None:
    from vecu.ecu.runtime import slots as s
    from vecu.ecu.runtime.loop import run_realtime
    from vecu.tools.rig.rtsetup import prepare_realtime

    bus = _open(channel)
    ecu = ObserverEcu(bus)
    ecu.warm_up()
    prepare_realtime(None)
    n = round(duration_s * 100)
    start, proc, cyc, taken = (np.zeros(n, dtype=np.int64) for _ in range(4))
    slot = ecu.outputs.signal_slot("ECU_STATUS", "CYCLE_COUNTER")
    state = {"k": 0, "taken": 0}

    def record(e: ObserverEcu) -> None:
        k = state["k"]
        if k < n:
            start[k] = e.c[s.C_LAST_NOW_NS]
            proc[k] = e.last_step_ns
            cyc[k] = int(e.outputs.values[slot])
            taken[k] = e.c[s.C_FRAMES_TAKEN] - state["taken"]
            state["taken"] = int(e.c[s.C_FRAMES_TAKEN])
            state["k"] = k + 1

    print("ready", file=sys.stderr, flush=True)
    try:
        run_realtime(ecu, lambda: False, max_cycles=n, on_cycle=record)
    finally:
        bus.shutdown()
    k = state["k"]
    Path(out).write_text(
        json.dumps(
            {
                "start": start[:k].tolist(),
                "proc": proc[:k].tolist(),
                "cyc": cyc[:k].tolist(),
                "taken": taken[:k].tolist(),
            }
        )
    )


def _stimulus_child(channel: str, periods: int, out: str) -> None:
    bus = _open(channel)
    frames = InputFrames()
    clock = time.monotonic_ns
    arr_mono, arr_bus, arr_cyc = [], [], []

    def pump(until: int) -> None:
        while (now := clock()) < until:
            msg = bus.recv((until - now) * 1e-9)
            if msg is not None and msg.arbitration_id == STATUS_ID:
                arr_mono.append(clock())
                arr_bus.append(msg.timestamp)
                arr_cyc.append(msg.data[7])

    try:
        t_end = clock() + 60 * 10**9
        while not arr_mono and clock() < t_end:  # the ECU is up
            pump(clock() + 50_000_000)
        sent = np.zeros(periods, dtype=np.int64)
        t0 = clock() + 20_000_000
        for k in range(periods):
            pump(t0 + k * ECU_CYCLE_NS)
            frames.send(bus)
            sent[k] = clock()
        pump(clock() + 5 * ECU_CYCLE_NS)
    finally:
        bus.shutdown()
    Path(out).write_text(
        json.dumps({"sent": sent.tolist(), "mono": arr_mono, "bus": arr_bus, "cyc": arr_cyc})
    )


def _arrivals(mono: np.ndarray, bus_s: np.ndarray) -> np.ndarray:
    """Kernel receive stamps moved onto the monotonic clock (see tools.hil.rig)."""
    bus = bus_s * 1e9
    fixed = bus + np.min(mono - bus)
    if np.median(mono - fixed) < 5e6:
        return np.minimum(fixed, mono).astype(np.int64)
    return mono


def combine(ecu: dict, stim: dict) -> dict:
    """The figures of the module docstring from the two processes' records."""
    s_n = np.asarray(ecu["start"], dtype=np.int64)
    p_n = np.asarray(ecu["proc"], dtype=np.int64)
    c_n = np.asarray(ecu["cyc"], dtype=np.int64)
    took = np.asarray(ecu["taken"], dtype=np.int64) > 0
    b_k = np.asarray(stim["sent"], dtype=np.int64)
    a = _arrivals(np.asarray(stim["mono"], dtype=np.int64), np.asarray(stim["bus"], dtype=float))
    a_cyc = np.asarray(stim["cyc"], dtype=np.int64)
    raw, wait, proc, deliv = [], [], [], []
    for b in b_k:
        cand = np.flatnonzero((s_n > b) & took)
        if not cand.size:
            continue
        n = cand[0]
        # the status frame of cycle n: its counter, the first arrival after the cycle's start
        hit = np.flatnonzero((a_cyc == c_n[n]) & (a >= s_n[n]))
        if not hit.size or a[hit[0]] - s_n[n] > 5 * ECU_CYCLE_NS:
            continue
        t_a = a[hit[0]]
        raw.append(t_a - b)
        wait.append(s_n[n] - b)
        proc.append(p_n[n])
        deliv.append(t_a - s_n[n] - p_n[n])
    if not raw:
        return {"skipped": "no period could be matched to the ECU cycle that used it"}
    wait_a, proc_a = np.asarray(wait), np.asarray(proc)
    return {
        "bus": "udp_multicast across processes (network namespace, loopback)",
        "periods": int(b_k.size),
        "matched": len(raw),
        "raw_response": stats(np.asarray(raw)),
        "phase_wait": stats(wait_a),
        "processing": stats(proc_a),
        "delivery": stats(np.asarray(deliv)),
        "e2e": stats(wait_a + proc_a),
    }


def cross_process(duration_s: float = 4.0) -> dict:
    """ECU and stimulus as two processes in a network namespace (skipped with a reason)."""
    with NetNs("vecu-bench") as ns:
        if not ns.ok:
            return {"skipped": ns.why}
        tmp = Path(tempfile.mkdtemp(prefix="vecu-latency-"))
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
        me = [sys.executable, "-m", "vecu.tools.bench.latency"]
        pre = ["ip", "netns", "exec", ns.name]
        rt_ecu, rt_stim = rt_prefix(20), rt_prefix(10)
        periods = round(duration_s * 100)
        ecu = subprocess.Popen(
            [*pre, *rt_ecu, *me, "_ecu", GROUP, str(duration_s + 3.0), str(tmp / "ecu.json")],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=root,
        )
        try:
            ecu.stderr.readline()  # "ready": compiled, looping
            st = subprocess.run(
                [*pre, *rt_stim, *me, "_stimulus", GROUP, str(periods), str(tmp / "stim.json")],
                capture_output=True,
                text=True,
                timeout=120,
                env=env,
                cwd=root,
            )
            ecu.wait(timeout=duration_s + 60)
        finally:
            if ecu.poll() is None:
                ecu.kill()
                ecu.wait()
            ecu.stderr.close()
        if st.returncode != 0 or ecu.returncode != 0:
            return {"skipped": f"a child failed: {st.stderr.strip()[-300:]}"}
        res = combine(
            json.loads((tmp / "ecu.json").read_text()), json.loads((tmp / "stim.json").read_text())
        )
        res["realtime_priority"] = bool(rt_ecu)
        shutil.rmtree(tmp, ignore_errors=True)
        return res


def run(out_path: str | Path | None = None, quick: bool = False) -> dict:
    res = {
        "in_process": in_process(500 if quick else 3000),
        "udp_multicast": cross_process(1.5 if quick else 4.0),
    }
    if out_path:
        Path(out_path).write_text(json.dumps(res, indent=2))
    return res


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_ecu":
        _ecu_child(argv[1], float(argv[2]), argv[3])
        return 0
    if argv and argv[0] == "_stimulus":
        _stimulus_child(argv[1], int(argv[2]), argv[3])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    print(json.dumps(run(args.out, args.quick), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
