"""One run of a campaign, as a worker runs it: ``run_cell(cell) -> row``.

A sweep run is exactly what ``vecu run`` builds from the same options (``rerun_line`` is
that command line): ``EmbeddedRun`` with the scenario, vehicle, model, seed, sensors (plus
the draw's offsets), observer parameters, mode, faults, duration and the draw's car; truth
frames on the bus as ``vecu run`` has them; scored by ``tools.rig.metrics`` inside
``EmbeddedRun``. Only the bus differs: the copy-free lockstep bus (``tools.buses.lockstep``),
which delivers the same frames in the same order, so the estimates are bit-identical; and
no log, CSV or report is written (the row is the result).

A fleet run (``kind="replay"``) is ``vecu replay LOG`` into a scratch folder; its summary
gives the row: the metrics when the log carries truth frames (a log of ``vecu run``; another
car's log has none, its metrics are null), valid fraction, counters, the mode that ran.

``wall_s`` and ``cpu_s`` (the worker process's CPU time over the run) tell a slow run from a
starved one: on a busy machine wall_s grows, cpu_s does not.

The row: the cell's inputs, the metrics (every key of ``tools.rig.metrics.paper_metrics`` the
run has, and ``valid_fraction``), the ECU's scalar counters as ``c_<name>``, frames, simulated
and wall time, the worker, and ``error`` (a user-facing sentence) when the run could not be
done: a run that fails the same way every time is a finished run, not one to retry.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shlex
import socket
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError
from vecu.tools.campaign.spec import Cell
from vecu.tools.cli.errors import UserError


def _replay_options(cell: Cell) -> list[str]:
    """The ``vecu replay`` options of a fleet cell (those it sets)."""
    args: list[str] = []
    for opt, v in (("--dbc", cell.dbc), ("--mapping", cell.mapping),
                   ("--params", cell.params), ("--mode", cell.mode)):  # fmt: skip
        if v:
            args += [opt, v]
    return args


def rerun_line(cell: Cell) -> str:
    """The ``vecu run`` (or ``vecu replay``) line that reproduces this row alone."""
    if cell.kind == "replay":
        return shlex.join(["vecu", "replay", cell.log, *_replay_options(cell)])
    args = ["vecu", "run", "--scenario", cell.scenario, "--model", cell.model,
            "--mode", cell.mode, "--sensors", cell.sensors, "--seed", str(cell.seed)]  # fmt: skip
    if cell.vehicle:
        args += ["--vehicle", str(cell.vehicle)]
    if cell.params:
        args += ["--params", cell.params]
    if cell.faults:
        args += ["--faults", cell.faults]
    if cell.duration:
        args += ["--duration", repr(cell.duration)]
    if cell.vary:
        args += ["--vary", cell.vary]
    return shlex.join(args)


def _scalars(prefix: str, d: dict[str, Any]) -> dict[str, Any]:
    """The numbers of ``d`` (nested tables left out; a bool as 0/1), keys prefixed."""
    return {
        f"{prefix}{k}": int(v) if isinstance(v, bool) else v
        for k, v in d.items()
        if isinstance(v, int | float)
    }


def _sweep_row(cell: Cell) -> dict[str, Any]:
    from vecu.ecu.observer import MODE_NAMES
    from vecu.tools.buses.fault import bus_wrapper
    from vecu.tools.cli.plantopts import load_scenario, sensor_config
    from vecu.tools.cli.vary import parse_vary
    from vecu.tools.faults import load_faults
    from vecu.tools.rig.embedded import EmbeddedRun

    scenario = load_scenario(cell.scenario)
    if cell.vehicle:
        scenario = replace(scenario, vehicle=cell.vehicle)
    vary = parse_vary(cell.vary) if cell.vary else None
    sensors = sensor_config(cell.sensors)
    if vary is not None:
        sensors = vary.sensors(sensors)
    wrap = bus_wrapper(load_faults(cell.faults)) if cell.faults else None
    run = EmbeddedRun(
        scenario,
        model=cell.model,
        seed=cell.seed,
        sensors=sensors,
        params=cell.params or None,
        mode=MODE_NAMES.index(cell.mode),
        duration=cell.duration or None,
        bus_wrapper=wrap,
        bus="lockstep",
        variation=vary.plant if vary else None,
    )
    res = run.run()
    row: dict[str, Any] = dict(res.metrics)
    row |= _scalars("c_", res.counters)
    row["vehicle_run"] = run.sim.scenario.vehicle  # the CommonRoad set that ran
    row["frames"] = res.frames
    row["sim_s"] = res.sim_s
    if wrap is not None:
        injected = wrap.last.summary().get("injected", {})
        row |= _scalars("fault_", injected)
    return row


def _replay_row(cell: Cell) -> dict[str, Any]:
    from vecu.tools.cli import main

    with tempfile.TemporaryDirectory(prefix="vecu-campaign-") as tmp:
        out = Path(tmp) / "replay"
        argv = ["replay", cell.log, "--out", str(out), "--json", *_replay_options(cell)]
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            status = main(argv)
        if status != 0:
            lines = err.getvalue().strip().splitlines() or [f"exit status {status}"]
            raise UserError(lines[-1].removeprefix("vecu replay: error: "))
        doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    row: dict[str, Any] = _scalars("", doc.get("metrics") or {})  # null: no truth in the log
    for k in ("valid_fraction", "cycles", "duration_s"):
        if isinstance(doc.get(k), int | float):
            row[k] = doc[k]
    row["mode"] = doc["mode"]  # the mode that ran (the log's, the mapping's or the spec's)
    row["frames"] = int(doc["frames_in_log"])
    row["sim_s"] = float(doc.get("duration_s") or 0.0)
    row |= _scalars("c_", doc.get("counters") or {})
    return row


def run_cell(cell: Cell) -> dict[str, Any]:
    """Run one cell to its row (on a worker; ``error`` set when it could not run)."""
    from vecu.plant.models.base import ModelRangeError

    t0, c0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = cell.inputs()
    try:
        row |= _replay_row(cell) if cell.kind == "replay" else _sweep_row(cell)
        row["error"] = ""
    except (ConfigError, UserError, ModelRangeError, FileNotFoundError) as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - c0  # below wall_s: the worker waited for a core
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["rerun"] = rerun_line(cell)
    return row
