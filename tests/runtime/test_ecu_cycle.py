"""The ECU cycle on a scripted bus: validity, status frame, own/foreign IDs, bus errors."""

from __future__ import annotations

import math

import can
import cantools
import numpy as np

from vecu import dbc
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

OUT = cantools.database.load_file(str(dbc.path(dbc.OUTPUTS)))


def _run(ecu, bus, inputs, cycles, t0=0, skip=()):
    for k in range(cycles):
        bus.queue.extend(inputs.cycle(skip=skip))
        ecu.step(t0 + k * 10_000_000)
    return t0 + cycles * 10_000_000


def _last(bus, name):
    fid = OUT.get_message_by_name(name).frame_id
    msg = [m for m in bus.sent if m.arbitration_id == fid][-1]
    return OUT.decode_message(fid, msg.data, decode_choices=False)


def test_valid_inputs_give_valid_estimates_and_status(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    _run(ecu, scripted_bus, inputs, 60)
    assert len(scripted_bus.sent) == 60 * N_OUT  # every output once per cycle, never more
    st = _last(scripted_bus, "ECU_STATUS")
    assert st["INPUT_VALID_WS_FRONT"] == st["INPUT_VALID_WS_REAR"] == 1
    assert st["INPUT_VALID_IMU"] == st["INPUT_VALID_SAS"] == 1
    assert st["CYCLE_COUNTER"] == 59
    assert st["OBSERVER_MODE"] == 0
    sp = _last(scripted_bus, "EST_VEHICLE_SPEED")
    radius = ecu.params.to_array()[29]
    assert abs(sp["VX"] - 60.0 * radius) < 0.1
    assert ecu.c[s.C_OUTPUTS_VALID] == 1


def test_startup_needs_recovery_cycles(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    valid = []
    for k in range(20):
        scripted_bus.queue.extend(inputs.cycle())
        ecu.step(k * 10_000_000)
        valid.append(int(ecu.c[s.C_OUTPUTS_VALID]))
    # E2E needs 2 frames for VALID (cycle 1), then 10 good cycles of recovery
    assert valid.index(1) == 1 + int(ecu.cfg[s.G_RECOVERY_CYCLES]) - 1
    assert all(valid[valid.index(1) :])


def test_own_echo_ignored_and_foreign_flagged(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 30)
    echo = scripted_bus.sent[-7]  # what we sent for EST_WHEEL_TORQUE last cycle
    scripted_bus.queue.append(
        can.Message(arbitration_id=echo.arbitration_id, data=echo.data, is_extended_id=False)
    )
    _run(ecu, scripted_bus, inputs, 1, t0=t)
    assert ecu.c[s.C_OWN_ECHO] == 1 and ecu.c[s.C_FOREIGN_TX] == 0
    scripted_bus.queue.append(
        can.Message(arbitration_id=0x300, data=bytes(8), is_extended_id=False)
    )
    _run(ecu, scripted_bus, inputs, 1, t0=t + 10_000_000)
    assert ecu.c[s.C_FOREIGN_TX] == 1
    assert _last(scripted_bus, "ECU_STATUS")["FOREIGN_TX"] == 1
    assert ecu.c[s.C_OUTPUTS_VALID] == 1  # a foreign frame changes no estimate


def test_unknown_ids_are_counted_and_change_nothing(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 30)
    before = ecu.inputs.values.copy()
    scripted_bus.queue.extend(
        [
            can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False),
            can.Message(arbitration_id=0xA0, data=bytes(8), is_extended_id=True),
            can.Message(arbitration_id=0xB0, is_remote_frame=True, is_extended_id=False),
        ]
    )
    ecu.step(t)
    assert ecu.c[s.C_UNKNOWN_ID] == 3
    assert np.array_equal(ecu.inputs.values, before)


def test_send_failures_are_counted_and_survived(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 20)
    scripted_bus.fail_send = True
    t = _run(ecu, scripted_bus, inputs, 5, t0=t)
    assert ecu.c[s.C_TX_ERRORS] == 5 * N_OUT
    scripted_bus.fail_send = False
    _run(ecu, scripted_bus, inputs, 1, t0=t)
    st = _last(scripted_bus, "ECU_STATUS")
    assert st["TX_DEGRADED"] == 1
    assert ecu.c[s.C_CYCLES] == 26


def test_receive_failures_are_counted_and_survived(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 20)
    scripted_bus.fail_recv = True
    for k in range(3):
        ecu.step(t + k * 10_000_000)
    assert ecu.c[s.C_RX_ERRORS] == 3
    assert ecu.c[s.C_CYCLES] == 23


def test_implausible_wheel_speed_invalidates(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 20)
    c = inputs.codec
    c.set_values(c.message_index("WHEEL_SPEED_FRONT"), {"WS_FL": 200.0})
    _run(ecu, scripted_bus, inputs, 1, t0=t)
    assert not ecu.c[s.C_VALID_MASK] & 1
    assert ecu.c[s.C_PLAUSIBILITY + s.IN_WSF] >= 1
    tq = _last(scripted_bus, "EST_WHEEL_TORQUE")
    assert tq["T_FL"] == -4096  # the invalid raw -2048 at 2 N m per bit
    fz = _last(scripted_bus, "EST_TIRE_FZ")
    assert fz["FZ_FL"] < 20475  # loads depend on the IMU only: still valid


def test_clock_jumps_cause_no_false_timeouts(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    t = _run(ecu, scripted_bus, inputs, 20)
    for now in (t + 10**12, t - 10**10, t - 10**10, t + 5 * 10**9):  # jump forward, back, zero
        scripted_bus.queue.extend(inputs.cycle())
        ecu.step(now)
    assert ecu.c[s.C_TIME_JUMPS] == 4
    assert sum(ecu.c[s.C_TIMEOUTS : s.C_TIMEOUTS + 4]) == 0
    assert ecu.c[s.C_OUTPUTS_VALID] == 1
    assert all(math.isfinite(v) for v in ecu.x[:24])


def test_after_a_long_outage_the_speeds_are_resynchronised(scripted_bus, inputs):
    ecu = ObserverEcu(scripted_bus)
    radius = ecu.params.to_array()[29]
    t = _run(ecu, scripted_bus, inputs, 60)
    for k in range(200):  # 2 s without any input frame (a bench switching scenarios)
        ecu.step(t + k * 10_000_000)
    t += 200 * 10_000_000
    assert ecu.c[s.C_OUTPUTS_VALID] == 0
    inputs.set(ws=20.0)  # the vehicle is now much slower
    t = _run(ecu, scripted_bus, inputs, 20, t0=t)
    assert ecu.c[s.C_OUTPUTS_VALID] == 1
    assert ecu.c[s.C_RESYNCS] == 1
    sp = _last(scripted_bus, "EST_VEHICLE_SPEED")
    assert abs(sp["VX"] - 20.0 * radius) < 0.1
    tq = _last(scripted_bus, "EST_WHEEL_TORQUE")
    assert abs(tq["T_FL"]) < 40  # constant speed: ~rolling resistance only
