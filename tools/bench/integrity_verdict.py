"""The integrity bench's judgement of a faulty run against its fault-free reference.

``expected_reasons``: the ECU_DIAG reasons that name the sensor a fault hits. For each figure
of ``FIGURES`` (a metric over what was sent VALID, ``valid_metrics``): ``ratio`` faulty /
fault-free, ``verdict`` OK if faulty <= ``TOLERANCE`` (1.5) x fault-free or <= the SPEC goal
(``tools.rig.metrics.GOALS``), MISS otherwise, "-" if nothing of it was sent VALID;
``compare`` gives a faulty row its ratios, verdicts and misses (``tools.bench.integrity``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from vecu.plant.sensors.faults import SensorFault
from vecu.tools.rig.embedded import DIAG_NAMES
from vecu.tools.rig.metrics import GOALS

NONE = "none"  # the fault-free reference
TOLERANCE = 1.5  # a VALID figure may grow to 1.5 x its fault-free value (SPEC 5)
# (metric key, column title) of the figures compared with the fault-free run
FIGURES = (
    ("vx_max_abs_err", "Vx"),
    ("vy_max_abs_err", "Vy"),
    ("yaw_max_abs_err_deg", "yaw"),
    ("fx_rel_rms_err", "Fx"),
    ("fy_rel_rms_err", "Fy"),
    ("fz_max_abs_err_daN", "Fz"),
    ("torque_rms_err", "T"),
)
_WS = tuple(n for n in DIAG_NAMES if n.startswith("WS_FAULT_"))
_GYRO = ("GYRO_FAULT", "GYRO_OFFSET_RANGE")
_ACCEL = ("ACCEL_FAULT", "AX_OFFSET_RANGE", "AY_OFFSET_RANGE")
SENDER_REASONS = {"abs": _WS, "imu": _GYRO + _ACCEL, "sas": ("STEER_FAULT",)}


def expected_reasons(faults: Iterable[SensorFault]) -> tuple[str, ...]:
    """The ECU_DIAG reasons that blame the sensor each fault hits."""
    out: list[str] = []
    for f in faults:
        head = f.kind.split("_")[0]
        if head == "wheel":
            out += [f"WS_FAULT_{w}" for w in f.wheels]
        elif head == "delay":
            out += SENDER_REASONS[f.sender]
        else:
            out += {"steer": ("STEER_FAULT",), "gyro": _GYRO, "imu": _ACCEL,
                    "ax": ("ACCEL_FAULT", "AX_OFFSET_RANGE"),
                    "ay": ("ACCEL_FAULT", "AY_OFFSET_RANGE")}[head]  # fmt: skip
    return tuple(dict.fromkeys(out))


def ratio(faulty: float | None, fault_free: float | None) -> float | None:
    """faulty / fault-free (None if either is missing; inf over a fault-free 0)."""
    if faulty is None or fault_free is None:
        return None
    if fault_free == 0.0:
        return 1.0 if faulty == 0.0 else math.inf
    return faulty / fault_free


def verdict(key: str, faulty: float | None, fault_free: float | None) -> str:
    """OK, MISS or "-" for one figure (module docstring)."""
    if faulty is None:
        return "-"
    if fault_free is not None and faulty <= TOLERANCE * fault_free:
        return "OK"
    return "OK" if key in GOALS and faulty <= GOALS[key] else "MISS"


def compare(row: dict[str, Any], ref: dict[str, Any] | None) -> dict[str, Any]:
    """``ref_valid``, ``ratio``, ``verdict``, ``misses`` of a faulty row against its reference."""
    fv, rv = row.get("valid") or {}, (ref or {}).get("valid") or {}
    ratios = {k: ratio(fv.get(k), rv.get(k)) for k, _ in FIGURES}
    verdicts = {k: verdict(k, fv.get(k), rv.get(k)) for k, _ in FIGURES}
    misses = [k for k, _ in FIGURES if verdicts[k] == "MISS"]
    return {"ref_valid": rv, "ratio": ratios, "verdict": verdicts, "misses": misses}
