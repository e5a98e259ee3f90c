"""The FMU's step cost: wall time of one 10 ms step through FMPy beside ``ecu.cycle``.

    python -m vecu.tools.bench.fmu_bench --out docs/fmu_bench.json

Over the same recorded input (the plant's frames of a two-track run, recorded first):
    ecu.cycle        ``ObserverEcu.step`` on a ``MemoryBus`` with the cycle's frames queued
    fmu.doStep       FMPy's ``doStep`` alone (signal port set, inputs already set)
    fmu.step_io      setReal + setInteger of the inputs, doStep, getReal/Integer/Boolean of
                     every output: what a master pays per step
Medians and p99 in microseconds, one process, one core; absolute times on this shared box
move 2-3x between runs, the ratios less.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import can
import numpy as np

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.buses.memory import MemoryBus
from vecu.tools.cli.fileio import write_json
from vecu.tools.cli.modes import resolve_mode
from vecu.tools.fmu.build import build_fmu
from vecu.tools.fmu.cosim import FmuInstance, PlantFeed


def _stats(ns: list[int]) -> dict[str, float]:
    a = np.array(ns[10:], dtype=np.float64) / 1e3  # the first cycles warm caches
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "n": a.size}


def run(cycles: int = 500) -> dict:
    feed = PlantFeed("paper_braking_in_turn", "twotrack", 0)
    frames, values = [], []
    for k in range(cycles):
        frames.append(feed.frames_at(k * ECU_CYCLE_NS))
        values.append(feed.encoder.values.copy())
    enc = feed.encoder
    feed.close()
    # ecu.cycle
    bus = MemoryBus()
    ecu = ObserverEcu(bus, mode=resolve_mode("auto", "cr_vehicle2"), publish_timing=False)
    ecu.warm_up()
    ids = {enc.message_names[i]: fid for i, fid in enumerate(enc.frame_id)}
    msgs = [[can.Message(arbitration_id=ids[m], is_extended_id=False, data=d) for m, d in fr]
            for fr in frames]  # fmt: skip
    cyc = []
    for k in range(cycles):
        for m in msgs[k]:
            bus.put(m)
        t0 = time.perf_counter_ns()
        ecu.step(k * ECU_CYCLE_NS)
        cyc.append(time.perf_counter_ns() - t0)
        bus.sent.clear()
    bus.shutdown()
    with tempfile.TemporaryDirectory() as tmp:
        fmu_path = build_fmu(Path(tmp) / "vecu_ecu.fmu")
        with FmuInstance(fmu_path) as fmu:
            fmu.initialize()
            sl = fmu.slave
            real_in = fmu.names("input", False, "Real")
            int_in = fmu.names("input", False, "Integer")
            slot = {n: enc.signal_slot(*n.split(".", 1)) for n in real_in + int_in}
            vr_r, vr_i = fmu.vr(real_in), fmu.vr(int_in)
            kinds = ((False, "Real"), (False, "Integer"), (False, "Boolean"), (True, None))
            outs = [fmu.vr(fmu.names("output", b, t)) for b, t in kinds]
            step, io = [], []
            for k in range(cycles):
                v = values[k]
                t0 = time.perf_counter_ns()
                sl.setReal(vr_r, [float(v[slot[n]]) for n in real_in])
                sl.setInteger(vr_i, [round(v[slot[n]]) for n in int_in])
                t1 = time.perf_counter_ns()
                sl.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
                t2 = time.perf_counter_ns()
                sl.getReal(outs[0])
                sl.getInteger(outs[1])
                sl.getBoolean(outs[2])
                sl.getInteger(outs[3])
                t3 = time.perf_counter_ns()
                step.append(t2 - t1)
                io.append(t3 - t0)
    c, s, i = _stats(cyc), _stats(step), _stats(io)
    return {
        "what": "wall time per 10 ms step, signal port set, two-track braking in turn",
        "ecu.cycle": c,
        "fmu.doStep": s,
        "fmu.step_io": i,
        "ratio_doStep_to_cycle": s["median_us"] / c["median_us"],
        "ratio_step_io_to_cycle": i["median_us"] / c["median_us"],
        "outputs_per_step": sum(len(o) for o in outs),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cycles", type=int, default=500)
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    doc = run(args.cycles)
    for k, v in doc.items():
        print(f"{k}: {v}")
    if args.out:
        write_json(args.out, doc)


if __name__ == "__main__":
    main()
