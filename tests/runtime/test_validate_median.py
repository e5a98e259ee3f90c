"""Wheel-speed plausibility against the median of the four (``ecu.runtime.validate``): one
wheel far from the others makes its own message invalid, never its partner axle's, and the
median of four is the mean of the two middle values (a wild wheel does not move it)."""

from __future__ import annotations

import pytest

from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import I_WS, I_WSQ
from vecu.ecu.runtime.validate import median4, plausible

WHEELS = ("FL", "FR", "RL", "RR")


@pytest.mark.parametrize(
    ("values", "median"),
    [((1.0, 2.0, 3.0, 4.0), 2.5), ((4.0, 3.0, 2.0, 1.0), 2.5), ((55.0, 55.0, 55.0, 0.0), 55.0),
     ((0.0, 300.0, 55.0, 56.0), 55.5), ((7.0, 7.0, 7.0, 7.0), 7.0)],
)  # fmt: skip
def test_the_median_of_four_is_the_mean_of_the_middle_two(values, median):
    assert median4(*values) == pytest.approx(median)


@pytest.mark.parametrize("k", range(4), ids=WHEELS)
@pytest.mark.parametrize("w", [0.0, 20.0, 120.0], ids=["stopped", "slow", "fast"])
def test_one_wheel_far_from_the_others_invalidates_its_own_message_only(k: int, w: float):
    e = ObserverEcu(None, params="cr_vehicle2")
    vals = e.inputs.values
    for j in range(4):
        vals[e.io[I_WS + j]] = 55.0  # ~19 m/s
        vals[e.io[I_WSQ + j]] = 0.0
    assert plausible(s.IN_WSF, vals, e.io, e.cfg) and plausible(s.IN_WSR, vals, e.io, e.cfg)
    vals[e.io[I_WS + k]] = w  # beyond the spread (15 rad/s, 50 % of the median) of the rest
    own, other = (s.IN_WSF, s.IN_WSR) if k < 2 else (s.IN_WSR, s.IN_WSF)
    assert not plausible(own, vals, e.io, e.cfg), f"{WHEELS[k]} at {w} rad/s is implausible"
    assert plausible(other, vals, e.io, e.cfg), "the other axle's wheels agree with the median"
