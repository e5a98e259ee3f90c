"""The declared training and test sets of identification and of the accuracy figures.

Identification (``vecu identify``) and tuning use the ``TRAINING`` scenarios only; the
accuracy figures (``tools/bench/accuracy.py``, the SPEC 5 goal "on scenarios and vehicles no
tuning has seen") are reported on ``TEST``. Both run on every CommonRoad vehicle of
``VEHICLES`` (a scenario's own vehicle is replaced, ``tools.rig.embedded.EmbeddedRun(vehicle=)``).
"""

from __future__ import annotations

TRAINING: tuple[str, ...] = (
    "calibration_drive",
    "step_steer",
    "accel_then_brake",
    "ramp_steer",
    # a hard straight braking (~0.85 g) with release and a second braking (issue 24: the tire
    # model's saturation and the brake ramps; TEST's hard_braking_release is another one)
    "hard_braking_stop",
)
TEST: tuple[str, ...] = (
    "paper_braking_in_turn",
    "sine_with_dwell",
    "double_lane_change",
    "accel_in_turn",
    # a hard straight braking with release at ~0.75 g (issue 24: the pitch bounce and the
    # brake ramps; no such run in the training set)
    "hard_braking_release",
)
VEHICLES: tuple[int, ...] = (1, 2, 3)

assert not set(TRAINING) & set(TEST), "a scenario cannot be in both sets"
