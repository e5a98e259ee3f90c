"""The spike stages' run length (G_SPIKE_MAX: the wheel speeds in ``ecu.runtime.integrity``, the
gyro in ``ecu.runtime.crosscheck``) as a bound on what reaches the observer, every mode, on a
scripted bus (no plant: steady straight driving).

The design (integrity's docstring, ``ekf``'s "replaced, replaced, gated, taken"): a burst of up
to two wrong samples (20 ms, a sensor's disturbance) never reaches the observer, and a change
that lasts reaches it from its third sample on (20 ms late, no more); the gyro's spike stage
keeps the same run. A run length read back from the configuration would follow a wrong
constant; these bounds do not.
"""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.observer import MODE_EKF, MODE_PAPER
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.crosscheck import I_RAW
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import I_WS

MODES = {"paper": MODE_PAPER, "ekf": MODE_EKF}
WS = 55.0  # [rad/s] ~19 m/s
STEP = 8.0  # [rad/s] beyond the spike gate (2.5 rad/s + 5 %), within the plausible spread
BURST = 2  # [samples] the longest burst that must never reach the observer
SETTLE = 100  # [cycles] of steady driving first


def _cycle(ecu: ObserverEcu, bus, inputs, k: int) -> tuple[np.ndarray, np.ndarray]:
    """One cycle; the wheel speeds the observer was given and the ones received."""
    bus.queue.extend(inputs.cycle())
    ecu.step(k * 10_000_000)
    received = np.array([ecu.inputs.values[ecu.io[I_WS + j]] for j in range(4)])
    return ecu.u[ob.OMEGA : ob.OMEGA + 4].copy(), received


def _settled(scripted_bus, inputs, mode: str) -> ObserverEcu:
    ecu = ObserverEcu(scripted_bus, params="cr_vehicle2", mode=MODES[mode])
    inputs.set(ws=WS)
    for k in range(SETTLE):
        _cycle(ecu, scripted_bus, inputs, k)
    assert ecu.c[s.C_VALID_MASK] == 0b1111 and ecu.c[s.C_OBSERVER_RUN] > 0
    assert ecu.c[s.C_SPIKES : s.C_SPIKES + 4].sum() == 0, "no spike in steady driving"
    return ecu


@pytest.mark.parametrize("mode", MODES)
def test_a_two_sample_burst_on_one_wheel_never_reaches_the_observer(scripted_bus, inputs, mode):
    ecu = _settled(scripted_bus, inputs, mode)
    mi = inputs.codec.message_index("WHEEL_SPEED_FRONT")
    k = SETTLE
    for _ in range(BURST):
        inputs.codec.set_values(mi, {"WS_FL": WS + STEP})
        given, received = _cycle(ecu, scripted_bus, inputs, k)
        k += 1
        assert received[0] == pytest.approx(WS + STEP, abs=0.01)
        assert abs(given[0] - WS) < 0.5, f"sample {k - SETTLE} of the burst reached the observer"
        assert np.array_equal(given[1:], received[1:]), "the other wheels are taken as they are"
    inputs.codec.set_values(mi, {"WS_FL": WS})
    given, received = _cycle(ecu, scripted_bus, inputs, k)
    assert np.array_equal(given, received), "after the burst the samples are taken again"
    assert ecu.c[s.C_SPIKES] == BURST


@pytest.mark.parametrize("mode", MODES)
def test_a_lasting_step_reaches_the_observer_from_its_third_sample(scripted_bus, inputs, mode):
    ecu = _settled(scripted_bus, inputs, mode)
    inputs.set(ws=WS + STEP)  # every wheel: a real change (no wheel disagrees with another)
    taken = []
    for n in range(10):
        given, received = _cycle(ecu, scripted_bus, inputs, SETTLE + n)
        assert received == pytest.approx(np.full(4, WS + STEP), abs=0.01)
        taken.append(bool(np.array_equal(given, received)))
    assert taken[:BURST] == [False] * BURST, "the first samples of a step are held as spikes"
    assert all(taken[BURST:]), f"a lasting step is taken from its third sample: {taken}"


def _gyro_cycle(ecu: ObserverEcu, bus, inputs, k: int) -> float:
    """One cycle; the yaw rate the spike stage took (crosscheck's I_RAW: spikes removed)."""
    bus.queue.extend(inputs.cycle())
    ecu.step(k * 10_000_000)
    return float(ecu.x[ob.X_INTEG + I_RAW])


GYRO_STEP = 0.3  # [rad/s] beyond the gyro's jump gate (G_GYRO_JUMP 0.2 rad/s in a cycle)


@pytest.mark.parametrize("mode", MODES)
def test_a_two_sample_gyro_burst_is_replaced_whole(scripted_bus, inputs, mode):
    ecu = _settled(scripted_bus, inputs, mode)
    k = SETTLE
    for _ in range(BURST):
        inputs.set(yaw=GYRO_STEP)
        assert abs(_gyro_cycle(ecu, scripted_bus, inputs, k)) < 1e-3, "a burst sample taken"
        k += 1
    inputs.set(yaw=0.0)
    assert abs(_gyro_cycle(ecu, scripted_bus, inputs, k)) < 1e-3
    assert ecu.c[s.C_GYRO_SPIKES] == BURST


@pytest.mark.parametrize("mode", MODES)
def test_a_lasting_gyro_step_is_taken_from_its_third_sample(scripted_bus, inputs, mode):
    ecu = _settled(scripted_bus, inputs, mode)
    inputs.set(yaw=GYRO_STEP)
    taken = [
        abs(_gyro_cycle(ecu, scripted_bus, inputs, SETTLE + n) - GYRO_STEP) < 1e-3 for n in range(6)
    ]
    assert taken == [False] * BURST + [True] * (6 - BURST), f"gyro step taken: {taken}"
    assert ecu.c[s.C_GYRO_SPIKES] == BURST
