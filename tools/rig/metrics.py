"""The accuracy metrics (SPEC section 5): one definition for every report, bench, test and run.

Arrays are keyed by the names of ``plant.truth.NAMES``: ``vx vy yaw_rate yaw sideslip`` and
``fx_FL..fx_RR``, ``fy_*``, ``fz_*``, ``torque_*``; ``truth[k]`` and ``est[k]`` are sampled at the
same instants (same length). Keys missing from either side are skipped (their metric is absent);
samples where either side is NaN (an estimate sent INVALID) are left out of that key's figure.

Headline metrics (the paper's definitions; ``paper_metrics`` returns floats):
    vx_max_abs_err           [m/s]   max |Vx^ - Vx|
    vy_max_abs_err           [m/s]   max |Vy^ - Vy|
    yaw_rate_max_abs_err     [rad/s] max |r^ - r|
    yaw_max_abs_err_deg      [deg]   max |psi^ - psi|
    sideslip_max_abs_err_deg [deg]   max |beta^ - beta|
    fx_rel_rms_err           [-]     RMS error over RMS truth, pooled over the four wheels, over
                                     the samples where that wheel's |Fx| exceeds ``FORCE_FLOOR``
                                     (300 N): sqrt(sum e^2 / sum Fx^2). A run where no wheel
                                     exceeds the floor has no relative figure (the key is absent)
                                     and reports ``fx_max_abs_err_N`` alone.
    fx_max_abs_err_N         [N]     max |Fx^ - Fx| over all samples and wheels (always given)
    fy_rel_rms_err, fy_max_abs_err_N  the same for Fy
    fz_max_abs_err_daN       [daN]   max |Fz^ - max(Fz, 0)|, worst wheel (per wheel:
                                     ``..._daN_<W>``). A contact force is never negative: the
                                     multi-body plant's Fz is its tire spring's force (K_zt
                                     times the deflection, with no contact check), which goes
                                     negative when a wheel is in the air (vehicle 2's sine with
                                     dwell: FR -19 daN), where the road carries 0
    torque_rms_err           [N m]   RMS of T^ - T, worst wheel (per wheel: ``torque_rms_err_<W>``)
    torque_max_abs_err_<W>   [N m]   max |T^ - T| per wheel
Secondary figures, named for what they are (never compared with the paper's targets):
    fx_peak_rel_err_<W>, fx_peak_rel_err   [-]  max_t |e| / max_t |Fx| per wheel, worst wheel,
                                                for wheels whose peak exceeds the floor (one
                                                spike decides it; a small peak inflates it)
    fy_peak_rel_err_<W>, fy_peak_rel_err   the same for Fy
``PAPER_FIGURES`` are the paper's published figures (Callas, braking in turn), ``GOALS`` the
SPEC's accuracy goal, ``STUDY_FIGURES`` the bar an estimator beyond the paper must clear
(issue 13); ``compare`` pairs a metrics dict with one of them for reports.
"""

from __future__ import annotations

import math

import numpy as np

WHEELS = ("FL", "FR", "RL", "RR")
FORCE_FLOOR = 300.0  # [N] Fx, Fy samples at or below it are left out of the relative figure

# The paper's Callas figures for its braking in turn (SPEC section 5), same units as the metrics.
PAPER_FIGURES: dict[str, float] = {
    "vx_max_abs_err": 0.06,
    "vy_max_abs_err": 0.16,
    "yaw_max_abs_err_deg": 0.37,
    "fx_rel_rms_err": 0.02,
    "fy_rel_rms_err": 0.10,
    "fz_max_abs_err_daN": 17.0,
}
# The SPEC's accuracy goal on scenarios and vehicles no tuning has seen.
GOALS: dict[str, float] = {
    "vx_max_abs_err": 0.06,
    "vy_max_abs_err": 0.10,
    "yaw_max_abs_err_deg": 0.37,
    "fx_rel_rms_err": 0.03,
    "fy_rel_rms_err": 0.06,
    "fz_max_abs_err_daN": 17.0,
    "torque_rms_err": 20.0,
}
# What an independent study reached (issue 13): the bar of the estimator beyond the paper.
STUDY_FIGURES: dict[str, float] = {
    "vx_max_abs_err": 0.06,
    "vy_max_abs_err": 0.10,
    "yaw_max_abs_err_deg": 0.37,
    "fx_rel_rms_err": 0.05,
    "fy_rel_rms_err": 0.075,
    "fz_max_abs_err_daN": 25.0,
    "torque_rms_err": 30.0,
}
# Kept for callers that name the paper's figures as targets.
PAPER_TARGETS = PAPER_FIGURES
HEADLINE = (
    "vx_max_abs_err",
    "vy_max_abs_err",
    "yaw_max_abs_err_deg",
    "sideslip_max_abs_err_deg",
    "fx_rel_rms_err",
    "fy_rel_rms_err",
    "fz_max_abs_err_daN",
    "torque_rms_err",
)


def _pair(truth: dict[str, np.ndarray], est: dict[str, np.ndarray], key: str):
    if key not in truth or key not in est:
        return None
    a = np.asarray(truth[key], dtype=np.float64)
    b = np.asarray(est[key], dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"truth and estimate of {key!r} differ in shape: {a.shape} vs {b.shape}")
    # an estimate sent INVALID (NaN: its quality said so) is not scored; how often that
    # happened is the quality counters' figure, not an accuracy figure
    keep = np.isfinite(a) & np.isfinite(b)
    if not keep.any():
        return None
    return (a, b) if keep.all() else (a[keep], b[keep])


def _force_metrics(q: str, truth, est, out: dict[str, float]) -> None:
    """Pooled, floored relative RMS error of Fx or Fy, its max in N, and the peak figures."""
    num = den = 0.0
    max_abs = None
    peak_worst = None
    for w in WHEELS:
        pr = _pair(truth, est, f"{q}_{w}")
        if pr is None:
            continue
        t, e = pr[0], pr[1] - pr[0]
        above = np.abs(t) > FORCE_FLOOR
        num += float(np.sum(e[above] ** 2))
        den += float(np.sum(t[above] ** 2))
        m = float(np.max(np.abs(e)))
        max_abs = m if max_abs is None else max(max_abs, m)
        peak = float(np.max(np.abs(t)))
        if peak > FORCE_FLOOR:  # a small peak would only inflate the figure (14 N gave 12)
            rel = m / peak
            out[f"{q}_peak_rel_err_{w}"] = rel
            peak_worst = rel if peak_worst is None else max(peak_worst, rel)
    if max_abs is None:
        return
    out[f"{q}_max_abs_err_N"] = max_abs
    if peak_worst is not None:
        out[f"{q}_peak_rel_err"] = peak_worst
    if den > 0.0:
        out[f"{q}_rel_rms_err"] = math.sqrt(num / den)


def contact_truth(key: str, t: np.ndarray) -> np.ndarray:
    """The truth a metric scores ``key`` against: a wheel's load is never below 0 (module
    docstring, fz_max_abs_err_daN); every other key as it is."""
    return np.maximum(t, 0.0) if key.startswith("fz_") else t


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
        if pr is not None:
            out[name] = float(np.max(np.abs(pr[1] - pr[0]))) * scale
    _force_metrics("fx", truth, est, out)
    _force_metrics("fy", truth, est, out)
    worst = None
    for w in WHEELS:
        pr = _pair(truth, est, f"fz_{w}")
        if pr is None:
            continue
        e = float(np.max(np.abs(pr[1] - contact_truth(f"fz_{w}", pr[0])))) / 10.0  # N -> daN
        out[f"fz_max_abs_err_daN_{w}"] = e
        worst = e if worst is None else max(worst, e)
    if worst is not None:
        out["fz_max_abs_err_daN"] = worst
    worst = None
    for w in WHEELS:
        pr = _pair(truth, est, f"torque_{w}")
        if pr is None:
            continue
        err = pr[1] - pr[0]
        rms = float(np.sqrt(np.mean(err**2)))
        out[f"torque_rms_err_{w}"] = rms
        out[f"torque_max_abs_err_{w}"] = float(np.max(np.abs(err)))
        worst = rms if worst is None else max(worst, rms)
    if worst is not None:
        out["torque_rms_err"] = worst
    return out


def compare(
    metrics: dict[str, float], figures: dict[str, float] | None = None
) -> list[tuple[str, float, float, bool]]:
    """(key, measured, figure, met) for every figure whose metric was computed."""
    figures = PAPER_FIGURES if figures is None else figures
    return [(k, metrics[k], v, metrics[k] <= v) for k, v in figures.items() if k in metrics]


compare_to_targets = compare
