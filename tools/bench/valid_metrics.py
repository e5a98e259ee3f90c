"""Scores of one run's quality codes: accuracy over what was sent VALID, shares, detection.

Input: a ``tools.rig.embedded.RunResult`` (or anything with its fields): ``t`` [s] the time of each
ECU cycle, ``truth`` and ``est`` (dicts of arrays keyed like ``plant.truth.NAMES``, aligned:
``est[k][i]`` was sent at ``t[i]`` and is scored against ``truth[k][i]``), ``quality`` (m x 21
int8, the code sent for each estimate, columns ``ecu.runtime.iomap.QUALITY_ORDER``; 0 VALID,
1 DEGRADED, 2 INVALID) and ``sensor_fault`` (m, 0/1 as sent in EST_QUALITY).

    valid_metrics(res)          ``tools.rig.metrics.paper_metrics`` over, for each estimate, only
                                the samples it was sent VALID (quality 0); the yaw angle is
                                re-referenced at its own first VALID sample (an open-loop
                                integral, as ``EstimateRecorder.result`` does). Same keys and
                                units as ``paper_metrics`` (m/s, deg, [-], daN, N m).
    availability(res, t0)       {group: share [-] of the cycles at or after t0 [s] in which
                                the group's estimates were sent VALID}; groups ``GROUPS``
                                (a wheel group pools its four wheels' codes).
    not_valid_share(res)        {estimate: share [-] of the cycles from its own first VALID
                                cycle to the end in which it was not sent VALID} (1.0 if it
                                never was): on a fault-free run, the quality's false alarms
                                beyond the start-up.
    sensor_fault_share(res)     share [-] of all cycles with SENSOR_FAULT = 1.
    detection(t, sensor_fault, diag, onset, expected)
                                ``detect_s`` [s]: the first cycle at or after ``onset`` [s]
                                with SENSOR_FAULT = 1, minus the onset (None: never);
                                ``blamed``: the ECU_DIAG reasons (``diag`` columns,
                                ``tools.rig.embedded.DIAG_NAMES``) nonzero in the
                                ``BLAME_WINDOW_S`` from that cycle; ``blame_right``: one of
                                ``expected`` among them (None if not detected);
                                ``blamed_other``: those blamed not expected.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from vecu.ecu.runtime.iomap import QUALITY_ORDER
from vecu.ecu.runtime.quality import Q_VALID
from vecu.tools.rig.embedded import DIAG_NAMES
from vecu.tools.rig.metrics import paper_metrics

BLAME_WINDOW_S = 1.0  # [s] from the detection: the reasons read as the blame
EPS_S = 1e-6  # [s] cycle times are k * 10 ms in floating point

_QUANTITY = {"T": "torque", "FX": "fx", "FY": "fy", "FZ": "fz"}


def estimate_key(qname: str) -> str:
    """The ``plant.truth`` key of a QUALITY_ORDER name (``T_FL`` -> ``torque_FL``)."""
    head, _, wheel = qname.partition("_")
    if head in _QUANTITY and wheel in ("FL", "FR", "RL", "RR"):
        return f"{_QUANTITY[head]}_{wheel}"
    return {"YAW_ANGLE": "yaw"}.get(qname, qname.lower())


KEYS: tuple[str, ...] = tuple(estimate_key(q) for q in QUALITY_ORDER)  # column order


def _groups() -> dict[str, tuple[int, ...]]:
    out: dict[str, tuple[int, ...]] = {}
    for i, q in enumerate(QUALITY_ORDER):
        g = q.split("_")[0] if q.split("_")[0] in _QUANTITY else q
        out[g] = (*out.get(g, ()), i)
    return out


# estimate groups of ``availability``: VX VY YAW_RATE YAW_ANGLE SIDESLIP T FX FY FZ -> columns
GROUPS: dict[str, tuple[int, ...]] = _groups()


def valid_metrics(res: Any) -> dict[str, float]:
    """``paper_metrics`` over each estimate's VALID samples (module docstring)."""
    truth: dict[str, np.ndarray] = {}
    est: dict[str, np.ndarray] = {}
    for j, key in enumerate(KEYS):
        if key not in res.truth or key not in res.est:
            continue
        ok = res.quality[:, j] == Q_VALID
        t = np.asarray(res.truth[key], dtype=np.float64)
        e = np.where(ok, np.asarray(res.est[key], dtype=np.float64), np.nan)
        if key == "yaw":
            first = np.flatnonzero(ok & np.isfinite(e))
            if not first.size:
                continue
            t, e = t - t[first[0]], e - e[first[0]]
        truth[key], est[key] = t, e
    return paper_metrics(truth, est)


def availability(res: Any, t0: float = 0.0) -> dict[str, float]:
    """Per estimate group, the share of cycles at or after ``t0`` [s] sent VALID."""
    after = np.asarray(res.t) >= t0
    q = res.quality[after]
    if not q.shape[0]:
        return {g: 0.0 for g in GROUPS}
    return {g: float(np.mean(q[:, list(cols)] == Q_VALID)) for g, cols in GROUPS.items()}


def not_valid_share(res: Any) -> dict[str, float]:
    """Per estimate, the share of cycles not VALID from its first VALID cycle on."""
    out = {}
    for j, key in enumerate(KEYS):
        ok = res.quality[:, j] == Q_VALID
        first = np.flatnonzero(ok)
        out[key] = float(np.mean(~ok[first[0] :])) if first.size else 1.0
    return out


def sensor_fault_share(res: Any) -> float:
    """Share of the cycles with SENSOR_FAULT = 1 (0.0 for a run without cycles)."""
    sf = np.asarray(res.sensor_fault)
    return float(np.mean(sf == 1)) if sf.size else 0.0


def detection(
    t: np.ndarray, sensor_fault: np.ndarray, diag: np.ndarray, onset: float, expected: Iterable[str]
) -> dict[str, Any]:
    """``detect_s`` [s], ``blamed``, ``blamed_other`` and ``blame_right`` (module docstring)."""
    t = np.asarray(t)
    hits = np.flatnonzero((t >= onset - EPS_S) & (np.asarray(sensor_fault) == 1))
    if not hits.size:
        return {"detect_s": None, "blamed": [], "blamed_other": [], "blame_right": None}
    k = int(hits[0])
    window = (t >= t[k] - EPS_S) & (t < t[k] + BLAME_WINDOW_S - EPS_S)
    blamed = [n for j, n in enumerate(DIAG_NAMES) if np.any(diag[window, j] != 0)]
    exp = set(expected)
    return {
        "detect_s": float(t[k] - onset),
        "blamed": blamed,
        "blamed_other": [n for n in blamed if n not in exp],
        "blame_right": bool(exp.intersection(blamed)),
    }
