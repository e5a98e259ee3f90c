"""Output frames take their length from the DBC, also when it is shorter than 8 bytes.

With ``tests/data/short_frames/vecu_outputs_short.dbc`` (EST_TIRE_FZ 6 bytes,
EST_VEHICLE_ANGLES 7 bytes) the ECU sends every frame with its DBC length, the frames
decode with cantools (the oracle) and pass the E2E check, and the ECU recognises its own
frames looped back as its own (the echo comparison uses the DBC length, not 8 bytes).
"""

from __future__ import annotations

import math
from pathlib import Path

import can
import cantools

from vecu.ecu.com import e2e
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu

SHORT_DBC = Path(__file__).resolve().parents[1] / "data" / "short_frames" / "vecu_outputs_short.dbc"
CYCLES = 40


def test_frames_have_the_dbc_length_and_decode_with_cantools(inputs, virtual_channel):
    db = cantools.database.load_file(str(SHORT_DBC))
    lengths = {m.frame_id: m.length for m in db.messages}
    assert sorted(set(lengths.values())) == [6, 7, 8]  # the fixture is what this test needs
    plant = can.Bus(interface="virtual", channel=virtual_channel)
    # the ECU's bus also hears its own frames: each must be taken as its own echo
    ecu_bus = can.Bus(interface="virtual", channel=virtual_channel, receive_own_messages=True)
    got: list[can.Message] = []
    try:
        ecu = ObserverEcu(ecu_bus, output_dbc=SHORT_DBC)
        ecu.warm_up()
        for k in range(CYCLES):
            inputs.send(plant)
            ecu.step(k * 10_000_000)
            while (msg := plant.recv(0.0)) is not None:
                got.append(msg)
    finally:
        plant.shutdown()
        ecu_bus.shutdown()
    assert len(got) == CYCLES * len(lengths)
    for msg in got:
        n = lengths[msg.arbitration_id]
        assert msg.dlc == n and len(msg.data) == n, (hex(msg.arbitration_id), msg.dlc)
        data_id = int(ecu.outputs.data_id[ecu.outputs.index_of_id(msg.arbitration_id)])
        assert e2e.check_bytes(msg.data, data_id) == e2e.OK
        db.decode_message(msg.arbitration_id, msg.data)  # raises on a wrong length
    last = {m.arbitration_id: m for m in got[-len(lengths) :]}

    def decoded(name: str) -> dict:
        fid = db.get_message_by_name(name).frame_id
        return db.decode_message(fid, last[fid].data)

    fz, angles = decoded("EST_TIRE_FZ"), decoded("EST_VEHICLE_ANGLES")
    est = ecu.estimates()
    for w in ("FL", "FR", "RL", "RR"):  # what was sent is the estimate, to the LSB
        assert 2000.0 < fz[f"FZ_{w}"] < 8000.0, fz
        assert math.isclose(fz[f"FZ_{w}"], est[f"EST_TIRE_FZ.FZ_{w}"], abs_tol=40.0)
    assert math.isclose(angles["SIDESLIP"], est["EST_VEHICLE_ANGLES.SIDESLIP"], abs_tol=1e-4)
    assert ecu.c[s.C_OUTPUTS_VALID] == 1
    # every frame it sent came back to it once, one cycle later, and was taken as its own
    assert ecu.c[s.C_OWN_ECHO] == (CYCLES - 1) * len(lengths)
    assert ecu.c[s.C_FOREIGN_TX] == 0
