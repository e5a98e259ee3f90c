"""Fresh-process co-simulations of the FMU: the exit status of every process that hosted it.

    python -m vecu.tools.bench.fmu_soak --runs 100 --out docs/fmu_soak.json    # fmpy.simulate_fmu
    python -m vecu.tools.bench.fmu_soak --host slave --runs 20

Each run is a new Python process (``python -m vecu.tools.bench.fmu_soak --child HOST FMU``)
that loads the FMU, co-simulates, frees it and exits; the parent waits for it (a timeout kills
it) and keeps its exit status: 0, or the signal that ended it (-6 SIGABRT, -11 SIGSEGV, as
``subprocess`` reports one). The child prints one JSON line of what it saw. Hosts:

    simulate_fmu   ``fmpy.simulate_fmu``, 1 s at 10 ms, a table of constant signal inputs
    slave          a plain fmpy ``FMU2Slave``: instantiate, 100 doSteps with the inputs set
                   and every Real output read, terminate, freeInstance (and fmpy's
                   freeLibrary with it)
    cosim          ``tools.fmu.cosim``: ``FmuInstance`` and ``cosimulate`` against the plant
    bad_reference  ``FmuInstance`` with logging, 100 doSteps, then getReal of a value
                   reference the FMU does not have, getInteger of a Real, setReal of an
                   output (each must be an FMI error status, not a crash), freeInstance

A child runs the source tree this module is in (its folder first on PYTHONPATH), as the
parent does. Runs go ``--jobs`` at a time (default 2); the JSON written holds the exit
codes of every run and their count by code.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

HOSTS = ("simulate_fmu", "slave", "cosim", "bad_reference")
ROOT = Path(__file__).resolve().parents[2]  # the source tree the children import
STEP_S = 0.01  # [s] the FMU's communication step
WHEEL_SPEED = 20.0  # [rad/s] the constant wheel speeds of the input table (the rest 0)
TIMEOUT_S = 180.0


def _signal_inputs(md: Any) -> list[Any]:
    return [v for v in md.modelVariables if v.causality == "input" and "." in v.name
            and not v.name.startswith("bus.")]  # fmt: skip


def _value(var: Any) -> float:
    return WHEEL_SPEED if var.name.startswith("WHEEL") and var.type == "Real" else 0.0


def child_simulate_fmu(fmu: str, duration: float = 1.0) -> dict[str, Any]:
    import fmpy

    md = fmpy.read_model_description(fmu)
    ins = _signal_inputs(md)
    dtype = [("time", np.float64)] + [
        (v.name, np.float64 if v.type == "Real" else np.int32) for v in ins
    ]
    table = np.zeros(round(duration / STEP_S) + 1, dtype=dtype)
    table["time"] = np.arange(table.size) * STEP_S
    for v in ins:
        table[v.name] = _value(v)
    res = fmpy.simulate_fmu(fmu, stop_time=duration, step_size=STEP_S, input=table)
    return {"rows": len(res)}


def child_slave(fmu: str, steps: int = 100) -> dict[str, Any]:
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu)
    unzipped = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="soak")  # fmt: skip
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for v in _signal_inputs(md):
        setter = s.setReal if v.type == "Real" else s.setInteger
        setter([v.valueReference], [_value(v) if v.type == "Real" else 0])
    outs = [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type == "Real"]  # fmt: skip
    for k in range(steps):
        s.doStep(currentCommunicationPoint=k * STEP_S, communicationStepSize=STEP_S)
        last = s.getReal(outs)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return {"steps": steps, "valid_outputs": int(np.isfinite(last).sum())}


def child_cosim(fmu: str, duration: float = 0.5) -> dict[str, Any]:
    from vecu.tools.fmu.cosim import FmuInstance, cosimulate

    with FmuInstance(fmu) as inst:
        got = cosimulate(inst, "paper_braking_in_turn", model="twotrack", duration=duration)
    return {"cycles": got.cycles}


def child_bad_reference(fmu: str, steps: int = 100) -> dict[str, Any]:
    from vecu.tools.fmu.cosim import FmuInstance

    calls: list[dict[str, Any]] = []
    with FmuInstance(fmu, log=True) as inst:
        inst.initialize()
        for name in inst.names("input", False):
            inst.set(name, 0)
        sl = inst.slave
        outs = inst.vr(inst.names("output", False, "Real"))
        for k in range(steps):  # a run first: the reported SIGSEGV came after one
            inst.step(k * STEP_S)
            sl.getReal(outs)
        real = inst.vars["IMU_ACCEL_YAW.AX"].valueReference
        bad = max(inst.vars[n].valueReference for n in inst.vars) + 1000
        for what, call in (
            ("getReal unknown", lambda: sl.getReal([bad])),
            ("getInteger of a Real", lambda: sl.getInteger([real])),
            ("setReal of an output", lambda: sl.setReal(outs[:1], [1.0])),
        ):
            try:
                call()
                calls.append({"call": what, "status": 0})
            except Exception as exc:  # fmpy's FMICallException
                calls.append({"call": what, "status": int(getattr(exc, "status", -1))})
        inst.failed = True  # after fmi2Fatal only freeInstance (FMI 2.0)
        messages = [text for _, text in inst.messages]
    return {"calls": calls, "messages": messages, "bad_reference": bad}


CHILDREN = {
    "simulate_fmu": child_simulate_fmu,
    "slave": child_slave,
    "cosim": child_cosim,
    "bad_reference": child_bad_reference,
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def run_child(
    cmd: list[str], timeout: float, env: dict[str, str] | None = None
) -> tuple[int | str, str, str]:
    """``cmd`` in a child process in the source tree (``env``: default this one's, with the
    tree on PYTHONPATH): its exit code (a signal negative, or "timeout"), stdout and stderr.
    Always waited for; killed past ``timeout`` or when the caller is interrupted."""
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env or _env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        out, err = proc.communicate(timeout=timeout)
        code: int | str = proc.returncode
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        code = "timeout"
    finally:
        if proc.poll() is None:  # an interrupt of the parent: the child never outlives it
            proc.kill()
            proc.wait()
    return code, out, err


def last_json(out: str) -> dict[str, Any] | None:
    """The last line of ``out`` that is a JSON object (a child's report), or None."""
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    return json.loads(lines[-1]) if lines else None


def run_host(host: str, fmu: str | Path, timeout: float = TIMEOUT_S) -> dict[str, Any]:
    """One child process hosting the FMU; always waited for, killed past ``timeout``."""
    cmd = [sys.executable, "-m", "vecu.tools.bench.fmu_soak", "--child", host, str(fmu)]
    t0 = time.monotonic()
    code, out, err = run_child(cmd, timeout)
    seen = last_json(out)
    tail = [ln for ln in err.splitlines() if "missing input" not in ln][-8:]
    return {"exit": code, "seconds": time.monotonic() - t0, "seen": seen, "stderr": tail}


def soak(fmu: str | Path, host: str, runs: int, jobs: int = 2) -> dict[str, Any]:
    """``runs`` fresh processes hosting the FMU, ``jobs`` at a time."""
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        done = list(pool.map(lambda _: run_host(host, fmu), range(runs)))
    codes = [r["exit"] for r in done]
    secs = np.array([r["seconds"] for r in done])
    bad = [r for r in done if r["exit"] != 0]
    return {
        "what": f"{runs} fresh processes hosting the FMU through {host}, {jobs} at a time",
        "host": host,
        "runs": runs,
        "exit_codes": codes,
        "count_by_exit": {str(k): v for k, v in sorted(Counter(map(str, codes)).items())},
        "failed": len(bad),
        "seconds_median": float(np.median(secs)) if runs else 0.0,
        "seconds_max": float(secs.max()) if runs else 0.0,
        "first_failure_stderr": bad[0]["stderr"] if bad else [],
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--host", choices=HOSTS, default="simulate_fmu")
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--fmu", type=Path, help="an FMU built before (default: build one)")
    p.add_argument("--out", type=Path, help="write the summary as JSON")
    p.add_argument("--child", nargs=2, metavar=("HOST", "FMU"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        host, fmu = args.child
        print(json.dumps(CHILDREN[host](fmu)), flush=True)
        return
    from vecu.tools.cli.fileio import write_json
    from vecu.tools.fmu.build import build_fmu

    with tempfile.TemporaryDirectory(prefix="vecu-soak-") as tmp:
        fmu = args.fmu or build_fmu(Path(tmp) / "vecu_ecu.fmu")
        doc = soak(fmu, args.host, args.runs, args.jobs)
    for k, v in doc.items():
        if k != "exit_codes":
            print(f"{k}: {v}")
    if args.out:
        write_json(args.out, doc)
    sys.exit(1 if doc["failed"] else 0)


if __name__ == "__main__":
    main()
