"""The paper's accuracy metrics (SPEC section 5) over aligned time series of truth and estimate.

Arrays are keyed by the names of ``plant.truth.NAMES``: ``vx vy yaw_rate yaw sideslip`` and
``fx_FL..fx_RR``, ``fy_*``, ``fz_*``, ``torque_*``; ``truth[k]`` and ``est[k]`` are sampled at the
same instants (same length). Keys missing from either side are skipped (their metric is absent).

Metrics returned by ``paper_metrics`` (all floats):
    vx_max_abs_err          [m/s]   max |Vx^ - Vx|
    vy_max_abs_err          [m/s]   max |Vy^ - Vy|
    yaw_rate_max_abs_err    [rad/s] max |r^ - r|
    yaw_max_abs_err_deg     [deg]   max |psi^ - psi|
    sideslip_max_abs_err_deg [deg]  max |beta^ - beta|
    fx_rel_err_<W>          [-]     max_t |Fx^ - Fx| / max_t |Fx| for wheel W (the paper's
                                    "relative error": error peak over force peak, per wheel)
    fx_rel_err              [-]     the worst wheel of the above
    fx_rel_rms_err_<W>      [-]     RMS_t |Fx^ - Fx| / max_t |Fx| (less sensitive to one noisy
                                    sample); fx_rel_rms_err the worst wheel
    fy_rel_err_<W>, fy_rel_err, fy_rel_rms_err_<W>, fy_rel_rms_err   the same for Fy
    fz_max_abs_err_daN_<W>  [daN]   max |Fz^ - Fz| per wheel; fz_max_abs_err_daN the worst wheel
    torque_rms_err_<W>      [N m]   RMS of T^ - T per wheel;  torque_max_abs_err_<W> [N m] its max
    torque_rms_err          [N m]   the worst wheel's RMS
``PAPER_TARGETS`` holds the SPEC's targets for the keys it names (a metric meets its target when
it is <= the target); ``compare_to_targets`` pairs them for reports.
"""

from __future__ import annotations

import math

import numpy as np

WHEELS = ("FL", "FR", "RL", "RR")

# SPEC section 5 (the paper's Callas figures), same units as the metrics.
PAPER_TARGETS: dict[str, float] = {
    "vx_max_abs_err": 0.06,
    "vy_max_abs_err": 0.16,
    "yaw_max_abs_err_deg": 0.37,
    "fx_rel_err": 0.02,
    "fy_rel_err": 0.10,
    "fz_max_abs_err_daN": 17.0,
}


def _pair(truth: dict[str, np.ndarray], est: dict[str, np.ndarray], key: str):
    if key not in truth or key not in est:
        return None
    a = np.asarray(truth[key], dtype=np.float64)
    b = np.asarray(est[key], dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"truth and estimate of {key!r} differ in shape: {a.shape} vs {b.shape}")
    return a, b


def paper_metrics(truth: dict[str, np.ndarray], est: dict[str, np.ndarray]) -> dict[str, float]:
    """The SPEC section 5 metrics (see the module docstring for keys, units and definitions)."""
    out: dict[str, float] = {}
    for key, scale, name in (
        ("vx", 1.0, "vx_max_abs_err"),
        ("vy", 1.0, "vy_max_abs_err"),
        ("yaw_rate", 1.0, "yaw_rate_max_abs_err"),
        ("yaw", 180.0 / math.pi, "yaw_max_abs_err_deg"),
        ("sideslip", 180.0 / math.pi, "sideslip_max_abs_err_deg"),
    ):
        pr = _pair(truth, est, key)
        if pr is not None and pr[0].size:
            out[name] = float(np.max(np.abs(pr[1] - pr[0]))) * scale
    for q in ("fx", "fy"):
        worst = worst_rms = None
        for w in WHEELS:
            pr = _pair(truth, est, f"{q}_{w}")
            if pr is None or not pr[0].size:
                continue
            peak = float(np.max(np.abs(pr[0])))
            err = pr[1] - pr[0]
            inv = 1.0 / peak if peak > 0 else float("inf")
            rel = float(np.max(np.abs(err))) * inv
            rel_rms = float(np.sqrt(np.mean(err**2))) * inv
            out[f"{q}_rel_err_{w}"] = rel
            out[f"{q}_rel_rms_err_{w}"] = rel_rms
            worst = rel if worst is None else max(worst, rel)
            worst_rms = rel_rms if worst_rms is None else max(worst_rms, rel_rms)
        if worst is not None:
            out[f"{q}_rel_err"] = worst
            out[f"{q}_rel_rms_err"] = worst_rms
    worst = None
    for w in WHEELS:
        pr = _pair(truth, est, f"fz_{w}")
        if pr is None or not pr[0].size:
            continue
        e = float(np.max(np.abs(pr[1] - pr[0]))) / 10.0  # N -> daN
        out[f"fz_max_abs_err_daN_{w}"] = e
        worst = e if worst is None else max(worst, e)
    if worst is not None:
        out["fz_max_abs_err_daN"] = worst
    worst = None
    for w in WHEELS:
        pr = _pair(truth, est, f"torque_{w}")
        if pr is None or not pr[0].size:
            continue
        err = pr[1] - pr[0]
        rms = float(np.sqrt(np.mean(err**2)))
        out[f"torque_rms_err_{w}"] = rms
        out[f"torque_max_abs_err_{w}"] = float(np.max(np.abs(err)))
        worst = rms if worst is None else max(worst, rms)
    if worst is not None:
        out["torque_rms_err"] = worst
    return out


def compare_to_targets(metrics: dict[str, float]) -> list[tuple[str, float, float, bool]]:
    """(key, measured, target, met) for every target whose metric was computed."""
    return [
        (k, metrics[k], target, metrics[k] <= target)
        for k, target in PAPER_TARGETS.items()
        if k in metrics
    ]
