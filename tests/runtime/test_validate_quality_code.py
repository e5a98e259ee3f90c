"""Input validation (``ecu.runtime.validate``): a wheel-speed quality of 2 ("fault") or more
makes its message invalid, 0 and 1 do not; both through ``plausible`` and through a whole ECU
cycle on a scripted bus (every mode: validation does not depend on it)."""

from __future__ import annotations

import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import I_AX, I_AY, I_SWA, I_WS, I_WSQ, I_YAW
from vecu.ecu.runtime.validate import plausible

MODES = {"paper": MODE_PAPER, "ekf": MODE_EKF}
WHEELS = ("FL", "FR", "RL", "RR")


@pytest.mark.parametrize("k", range(4), ids=WHEELS)
def test_plausible_refuses_a_wheel_quality_of_2_or_more(k: int):
    e = ObserverEcu(None, params="cr_vehicle2")
    vals = e.inputs.values
    for j in range(4):
        vals[e.io[I_WS + j]] = 55.0
        vals[e.io[I_WSQ + j]] = 0.0
    m = s.IN_WSF if k < 2 else s.IN_WSR
    for q, ok in ((0.0, True), (1.0, True), (2.0, False), (3.0, False)):
        vals[e.io[I_WSQ + k]] = q
        assert plausible(m, vals, e.io, e.cfg) is ok, f"{WHEELS[k]} quality {q}"


def _run(ecu: ObserverEcu, bus, inputs, cycles: int, t0: int) -> int:
    for k in range(cycles):
        bus.queue.extend(inputs.cycle())
        ecu.step(t0 + k * 10_000_000)
    return int(ecu.c[s.C_VALID_MASK])


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("wheel", ["FR", "RL"])
def test_a_wheel_speed_frame_with_quality_2_makes_the_input_invalid(
    scripted_bus, inputs, mode: str, wheel: str
):
    ecu = ObserverEcu(scripted_bus, params="cr_vehicle2", mode=MODES[mode])
    msg = "WHEEL_SPEED_FRONT" if wheel in ("FL", "FR") else "WHEEL_SPEED_REAR"
    bit = 1 << (s.IN_WSF if msg == "WHEEL_SPEED_FRONT" else s.IN_WSR)
    mi = inputs.codec.message_index(msg)
    assert _run(ecu, scripted_bus, inputs, 30, 0) == 0b1111
    inputs.codec.set_values(mi, {f"WS_{wheel}_QUALITY": 1})  # degraded: still usable
    assert _run(ecu, scripted_bus, inputs, 3, 300_000_000) == 0b1111
    inputs.codec.set_values(mi, {f"WS_{wheel}_QUALITY": 2})  # fault
    mask = _run(ecu, scripted_bus, inputs, 1, 330_000_000)
    assert not mask & bit, f"quality 2 on {wheel}: {msg} must be invalid"
    assert mask | bit == 0b1111  # and only that message
    assert ecu.c[s.C_PLAUSIBILITY + (s.IN_WSF if bit == 1 else s.IN_WSR)] >= 1
    assert ecu.c[s.C_OUTPUTS_VALID] == 0


@pytest.mark.parametrize("m", [s.IN_IMU, s.IN_SAS], ids=["IMU", "SAS"])
def test_plausible_refuses_an_imu_or_sas_quality_of_2_or_more(m: int):
    from vecu.ecu.runtime.iomap import I_IMUQ, I_SASQ

    e = ObserverEcu(None, params="cr_vehicle2")
    vals = e.inputs.values
    vals[e.io[[I_AX, I_AY, I_YAW, I_SWA]]] = (0.5, -0.5, 0.05, 0.1)
    slot = e.io[I_IMUQ if m == s.IN_IMU else I_SASQ]
    for q, ok in ((0.0, True), (1.0, True), (2.0, False), (3.0, False)):
        vals[slot] = q
        assert plausible(m, vals, e.io, e.cfg) is ok, f"quality {q}"
