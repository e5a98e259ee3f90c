"""Validation of numbers in the project's parameter files (one sentence per mistake).

``number`` and ``per_wheel`` serve every TOML loader that reads physical values: the ECU's
vehicle parameters (``ecu.observer.params``, ``ekf_params``) and the plant's two-track table
(``plant.models.twotrack_params``). ``noun`` names what the file calls an entry ("key" or
"field"); the message names the file, the entry, the range and the unit.
"""

from __future__ import annotations

import math
from typing import Any

from vecu.common.errors import ConfigError


def number(where: str, name: str, val: Any, lo: float, hi: float, unit: str,
           noun: str = "key") -> float:  # fmt: skip
    """``val`` as a float in [lo, hi], or ``ConfigError`` (bools and non-finite refused)."""
    if isinstance(val, bool) or not isinstance(val, int | float):
        raise ConfigError(
            f"{where}: {noun} '{name}' must be a number in [{lo}, {hi}] {unit}, "
            f"got {type(val).__name__} {val!r}."
        )
    x = float(val)
    if not math.isfinite(x) or not lo <= x <= hi:
        raise ConfigError(f"{where}: {noun} '{name}' = {val!r} is outside [{lo}, {hi}] {unit}.")
    return x


def per_wheel(where: str, name: str, val: Any, lo: float, hi: float, unit: str,
              noun: str = "key") -> tuple[float, float, float, float]:  # fmt: skip
    """A scalar (all wheels), ``[front, rear]`` or ``[FL, FR, RL, RR]`` as four floats."""
    vals = val if isinstance(val, list) else [val]
    if len(vals) not in (1, 2, 4):
        raise ConfigError(
            f"{where}: {noun} '{name}' must be a number, [front, rear] or [FL, FR, RL, RR], "
            f"got a list of {len(vals)}."
        )
    nums = [number(where, name, v, lo, hi, unit, noun) for v in vals]
    if len(nums) == 1:
        nums *= 4
    elif len(nums) == 2:
        nums = [nums[0], nums[0], nums[1], nums[1]]
    return (nums[0], nums[1], nums[2], nums[3])
