"""A producer that stops: detection time, independent outputs, recovery (SPEC 6).

Stated in ``ecu/runtime/cycle.py``: dependent estimates are sent invalid at most 40 ms
after the ECU cycle that took the input's last good frame (< 50 ms after that frame
reached the bus, one cycle of reception latency on unaligned clocks); FZ depends on the
IMU only; outputs are valid again on the G_RECOVERY_CYCLES-th (10th) good cycle.

Model of each run: the producers send every 10 ms x (1 + drift), drift in +-0.5 %, with
a random start phase and 0-2 ms of delivery jitter per frame (so a cycle sometimes gets
two frames of one message and the next none); the ECU steps every 10 ms. One producer
(random) stops at a random time, then restarts with its counter continuing.

Pass criteria over 300 runs: detection <= 40 ms after the taking cycle and < 50 ms after
the last frame's arrival (worst case reported); FZ stays valid unless the IMU stopped,
the status frame is sent every cycle with the stopped input flagged; valid again exactly
10 cycles after the first restarted frame is taken; no babbling counted (the jitter's
double frames are allowed).
"""

from __future__ import annotations

import math
import os
import random
import sys

import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.ecu.runtime import slots as s

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import INPUT_NAMES, PERIOD_NS, ready_ecu, restore, snapshot

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

RUNS = 300
WORST: dict[str, float] = {}


@pytest.fixture(scope="module")
def ready():
    ecu, bus, inputs, t0 = ready_ecu(keep=True)
    yield ecu, bus, inputs, t0, snapshot(ecu)
    bus.shutdown()


def _one_run(ecu, bus, inputs, t0, rng: random.Random) -> dict:
    stopped = rng.randrange(4)
    name = INPUT_NAMES[stopped]
    drift = rng.uniform(-0.005, 0.005)
    phase = rng.uniform(0.0, PERIOD_NS)
    period = PERIOD_NS * (1.0 + drift)
    stop_t = t0 + rng.uniform(20, 40) * PERIOD_NS
    restart_t = stop_t + rng.uniform(10, 20) * PERIOD_NS

    schedule = sorted(  # (arrival time, message name): every frame of 200 cycles
        (t0 + phase + n * period + rng.uniform(0, 2e6), m)
        for n in range(-1, 201)
        for m in INPUT_NAMES
    )
    pos = 0

    def arrivals(t_to):
        """Frames that reached the bus since the previous call and before ``t_to``."""
        nonlocal pos
        start = pos
        while pos < len(schedule) and schedule[pos][0] < t_to:
            pos += 1
        return [a for a in schedule[start:pos] if a[0] >= t0 - PERIOD_NS]

    fz = ecu.outputs.signal_slot("EST_TIRE_FZ", "FZ_FL")
    vx = ecu.outputs.signal_slot("EST_VEHICLE_SPEED", "VX")
    last_arrival = last_take = detected = restart_take = valid_again = None
    fz_ok = flags_ok = True
    k = 0
    while valid_again is None and k < 200:
        t_e = t0 + k * PERIOD_NS
        delivered = False
        for t_arr, m in arrivals(t_e):
            if m == name and stop_t <= t_arr < restart_t:
                continue  # the producer is silent; its counter does not advance
            bus.queue.append(inputs.frame(m))
            if m == name:
                delivered = True
                if t_arr < stop_t:
                    last_arrival = t_arr
        n_sent = len(bus.sent)
        ecu.step(t_e)
        assert len(bus.sent) - n_sent == N_OUT  # the schedule: every output once per cycle
        if delivered and restart_take is None and t_e >= restart_t:
            restart_take = t_e
        elif delivered and t_e < restart_t:
            last_take = t_e
        if last_take is not None and detected is None and ecu.c[s.C_OUTPUTS_VALID] == 0:
            detected = t_e
            assert math.isnan(ecu.outputs.values[vx])
        if detected is not None and restart_take is None:
            fz_valid = math.isfinite(ecu.outputs.values[fz])
            fz_ok &= fz_valid == (name != "IMU_ACCEL_YAW")
            flags_ok &= not (ecu.c[s.C_VALID_MASK] >> stopped) & 1
        if restart_take is not None and ecu.c[s.C_OUTPUTS_VALID] == 1:
            valid_again = t_e
        k += 1
    return {
        "name": name,
        "detect_from_take_ms": (detected - last_take) / 1e6,
        "detect_from_arrival_ms": (detected - last_arrival) / 1e6,
        "recovery_cycles": round((valid_again - restart_take) / PERIOD_NS) + 1,
        "fz_ok": fz_ok,
        "flags_ok": flags_ok,
        "babbling": int(ecu.c[s.C_BABBLING_CYCLES]),
    }


def test_stopped_producer_detection_independence_and_recovery(ready):
    ecu, bus, inputs, t0, base = ready
    rng = random.Random(8)
    results = []
    for _ in range(RUNS):
        restore(ecu, base)
        bus.sent.clear()
        results.append(_one_run(ecu, bus, inputs, t0, rng))
    take = max(r["detect_from_take_ms"] for r in results)
    arrival = max(r["detect_from_arrival_ms"] for r in results)
    WORST.update(take=take, arrival=arrival)
    assert take <= 40.0 + 1e-9, take
    assert arrival < 50.0, arrival
    assert min(r["detect_from_take_ms"] for r in results) == pytest.approx(40.0)
    assert all(r["fz_ok"] and r["flags_ok"] for r in results)
    assert {r["recovery_cycles"] for r in results} == {int(ecu.cfg[s.G_RECOVERY_CYCLES])}
    assert all(r["babbling"] == base["c"][s.C_BABBLING_CYCLES] for r in results)
    assert {r["name"] for r in results} == set(INPUT_NAMES)
    print(f"worst detection: {take:.1f} ms after the taking cycle, {arrival:.2f} ms after arrival")


def test_recovery_after_frames_lost_on_the_bus_needs_one_more_frame(ready):
    """Frames lost (the producer kept counting): the first one back is a WRONGSEQUENCE."""
    ecu, bus, inputs, t0, base = ready
    restore(ecu, base)
    for k in range(10):  # the IMU frames of 10 cycles are lost
        frames = inputs.cycle()
        bus.queue.extend(f for f in frames if f.arbitration_id != inputs.frame_id("IMU_ACCEL_YAW"))
        ecu.step(t0 + k * PERIOD_NS)
    assert ecu.c[s.C_OUTPUTS_VALID] == 0
    good = 0
    while ecu.c[s.C_OUTPUTS_VALID] == 0:
        bus.queue.extend(inputs.cycle())
        ecu.step(t0 + (10 + good) * PERIOD_NS)
        good += 1
    assert good == int(ecu.cfg[s.G_RECOVERY_CYCLES]) + 1
    assert np.isfinite(ecu.x).all()
