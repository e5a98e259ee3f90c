"""The plant's output, recorded: frames and truth of whole lockstep runs, as block digests.

``record(name)`` runs one case of ``CASES`` (the whole plant of a lockstep run: simulation,
sensor suite, broadcaster with the input and truth contracts onto a bus that keeps every
frame) and returns, per ``BLOCK_NS`` of simulated time, a digest of the frames sent (ID, time,
bytes) and of the truth vector at every frame instant. ``record_truth(name)`` does the same
for the truth at every plant step of ``TRUTH_CASES`` (``Simulation.run(None)``).

Every case starts with the models' caches of settled start states emptied (``_fresh``): the
multi-body models report the resultant torque of the settling's last step in the truth at
t = 0 only when they settled in this process, 0 when the start came from the cache, so the
first truth row would depend on what ran before.

The fixture ``data/plant_output.json`` was written by the plant as it was before it was made
fast (issue 25): ``python -m tests.plant_sensors.plant_output`` writes it again (only do that
for a change that is meant to change the plant's output, and say so).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import can
import numpy as np

from vecu import dbc
from vecu.plant import scenarios
from vecu.plant.broadcaster import Broadcaster
from vecu.plant.contract.encoder import Encoder
from vecu.plant.models.base import ModelRangeError
from vecu.plant.scenarios import LongitudinalSegment
from vecu.plant.sensors import SensorSuite
from vecu.plant.sensors.config import PRESETS, SensorConfig
from vecu.plant.sensors.faults import SensorFault
from vecu.plant.simulator import Simulation

FIXTURE = Path(__file__).parent / "data" / "plant_output.json"
BLOCK_NS = 500_000_000  # [ns] one digest per half second of simulated time


def _faulty() -> SensorConfig:
    """Realistic sensors with faults of each family (wheels, steering, gyro, delay)."""
    faults = (
        SensorFault("wheel_stuck", ("FL",), onset=1.0, end=2.5),
        SensorFault("wheel_scale", ("RR",), 0.03, onset=0.5),
        SensorFault("steer_offset", size=3.0, onset=1.5),
        SensorFault("gyro_spike", size=1.0, onset=2.0, cycles=3),
        SensorFault("imu_yaw", size=5.0, onset=0.2),
        SensorFault("delay", onset=1.0, cycles=2, sender="abs"),
    )
    return dataclasses.replace(SensorConfig.realistic(), faults=faults)


# name: (scenario, vehicle, model, sensors, seed, attach: suite.attach (else
# add_step_listener, as tools.rig.embedded), truth frames on)
CASES = {
    "paper_v2_realistic": ("paper_braking_in_turn", 2, "mb", "realistic", 0, True, True),
    "sine_v1_offsets": ("sine_with_dwell", 1, "mb", "offsets", 0, False, True),
    "step_steer_twotrack_faults": ("step_steer", 2, "twotrack", "faulty", 3, True, True),
    "accel_brake_v3_ideal": ("accel_then_brake", 3, "mb", "ideal", 1, False, False),
    "double_lane_mb_cr": ("double_lane_change", 2, "mb_cr", "realistic", 5, False, True),
}
# truth at every plant step: every scenario the former plant ran (the fixture's; a scenario
# added since has no former run to compare with) on its own vehicle, both compiled models
FORMER_SCENARIOS = (
    "accel_in_turn", "accel_then_brake", "calibration_drive", "double_lane_change",
    "paper_braking_in_turn", "ramp_steer", "sine_with_dwell", "step_steer",
)  # fmt: skip
TRUTH_CASES = {f"{s}-{m}": (s, m) for s in FORMER_SCENARIOS for m in ("mb", "twotrack")}
MB_CR_SECONDS = 1.0  # [s] the package's path is slow: the double lane change's first second
# a run that ends in the multi-body model's range error (standstill), truth every 10 ms
STOP_CASES = ("mb", "mb_cr")


class _Keep(can.BusABC):
    """A bus that keeps (ID, time [ns], data) of every frame sent."""

    def __init__(self) -> None:
        self.channel_info = "keep"
        self.frames: list[tuple[int, int, bytes]] = []
        super().__init__(channel="keep")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.frames.append((msg.arbitration_id, round(msg.timestamp * 1e9), bytes(msg.data)))

    def _recv_internal(self, timeout: float | None):
        return None, False


def _fresh() -> None:
    """Empty both multi-body models' caches of settled starts (module docstring)."""
    from vecu.plant.models import mb_compiled, multibody

    mb_compiled._SETTLED.clear()
    multibody._SETTLED.clear()


def _sensors(name: str) -> SensorConfig:
    return _faulty() if name == "faulty" else PRESETS[name]()


def _digest(chunks: list[bytes]) -> str:
    return hashlib.blake2b(b"".join(chunks), digest_size=8).hexdigest()


def _blocks(items: list[tuple[int, bytes]], end_ns: int) -> list[str]:
    """Digest of the items (time [ns], bytes) of each BLOCK_NS of simulated time."""
    n = -(-end_ns // BLOCK_NS)
    chunks: list[list[bytes]] = [[] for _ in range(max(n, 1))]
    for t, b in items:
        chunks[min(t // BLOCK_NS, len(chunks) - 1)].append(b)
    return [_digest(c) for c in chunks]


def record(name: str) -> dict:
    """Frames and truth of case ``name`` of ``CASES``, as block digests."""
    scenario, vehicle, model, sensors, seed, attach, with_truth = CASES[name]
    sc = dataclasses.replace(scenarios.load(scenario), vehicle=vehicle)
    _fresh()
    sim = Simulation(sc, model, seed=seed)
    if model == "mb_cr":
        sim.duration_ns = round(MB_CR_SECONDS * 1e9)
    suite = SensorSuite(_sensors(sensors), seed=seed)
    if attach:
        suite.attach(sim)
    else:
        sim.add_step_listener(suite.on_plant_step)
    bus = _Keep()
    truth_dbc = Encoder.from_dbc(dbc.path(dbc.TRUTH)) if with_truth else None
    bcast = Broadcaster(bus, suite, Encoder.from_dbc(dbc.path(dbc.INPUTS)), truth_dbc)
    truths: list[tuple[int, bytes]] = []
    end = sim.duration_ns
    try:
        while (t := bcast.next_due_ns()) < end:
            sim.advance_to(t)
            bcast.send_due(t, sim.truth)
            truths.append((t, sim.truth.tobytes()))
    finally:
        bus.shutdown()
    frames = [(t, fid.to_bytes(4, "little") + t.to_bytes(8, "little") + d)
              for fid, t, d in bus.frames]  # fmt: skip
    return {
        "frames": len(frames),
        "frame_blocks": _blocks(frames, end),
        "truth_blocks": _blocks(truths, end),
        "samples": suite.samples,
        "saturations": int(bcast.inputs.saturations.sum()),
    }


def record_truth(name: str) -> dict:
    """Truth at every plant step of ``TRUTH_CASES[name]``, as block digests."""
    scenario, model = TRUTH_CASES[name]
    _fresh()
    sim = Simulation(scenario, model)
    try:
        rec = sim.run(None)
        error = None
    except ModelRangeError as exc:  # the fixture keeps the sentence
        rec, error = None, str(exc)
    if rec is None:
        return {"error": error, "t_ns": sim.t_ns}
    rows = np.column_stack([rec[k] for k in sorted(rec)])
    t_ns = np.round(rec["t"] * 1e9).astype(np.int64)
    items = [(int(t), r.tobytes()) for t, r in zip(t_ns, rows, strict=True)]
    return {"steps": len(items) - 1, "truth_blocks": _blocks(items, sim.duration_ns)}


def standstill() -> scenarios.Scenario:
    """A slow start and a hard brake: the multi-body model stops at about 2.7 s."""
    sc = scenarios.load("accel_then_brake")
    segments = (LongitudinalSegment(0.0, "speed", speed=6.0),
                LongitudinalSegment(0.5, "pedal", brake_force=400.0))  # fmt: skip
    return dataclasses.replace(sc, name="standstill", initial_speed=6.0, longitudinal=segments)


def record_stop(model: str) -> dict:
    """Truth every 10 ms of ``standstill()`` on ``model`` up to its range error."""
    _fresh()
    sim = Simulation(standstill(), model)
    items: list[tuple[int, bytes]] = []
    error = None
    try:
        while not sim.finished:
            sim.advance_to(sim.t_ns + 10_000_000)
            items.append((sim.t_ns, sim.truth.tobytes()))
    except ModelRangeError as exc:
        error = str(exc)
    items.append((sim.t_ns, sim.truth.tobytes()))  # the state the error left
    return {"error": error, "t_ns": sim.t_ns, "truth_blocks": _blocks(items, sim.duration_ns)}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = {
        "cases": {name: record(name) for name in CASES},
        "truth_cases": {name: record_truth(name) for name in TRUTH_CASES},
        "stop_cases": {model: record_stop(model) for model in STOP_CASES},
    }
    path = Path(argv[0]) if argv else FIXTURE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
