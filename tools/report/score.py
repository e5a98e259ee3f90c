"""Scoring of a run for the report, exactly as ``tools.rig.embedded`` scores it.

Only rows where the dependent estimates were sent valid count; the yaw angle (an open-loop
integral, erratum 8) is scored from the first valid row, both series shifted to start at 0
there, as the paper's figure does. The metrics are ``tools.rig.metrics.paper_metrics``; the
open-loop model (BO) is scored on the same rows, so the two columns of the report compare.

``score`` takes whole arrays; ``Scorer`` takes a run block by block (``add``) and keeps
only the sums and extremes the metrics are made of (memory independent of the run's
length): its ``result()`` is ``score`` of the blocks joined (the maxima exactly, the RMS
figures to float rounding of the summation order).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.tools.rig.embedded import SCORED_TRUTH
from vecu.tools.rig.metrics import FORCE_FLOOR, WHEELS, contact_truth, paper_metrics

_MAX_ERR = (  # key, scale, metric
    ("vx", 1.0, "vx_max_abs_err"),
    ("vy", 1.0, "vy_max_abs_err"),
    ("yaw_rate", 1.0, "yaw_rate_max_abs_err"),
    ("yaw", 180.0 / math.pi, "yaw_max_abs_err_deg"),
    ("sideslip", 180.0 / math.pi, "sideslip_max_abs_err_deg"),
)


def score(truth: dict, est: dict, valid: np.ndarray) -> dict[str, float]:
    v = valid == 1
    if not v.any():
        return {}
    t = {k: np.asarray(truth[k])[v] for k in SCORED_TRUTH}
    e = {k: np.asarray(est[k])[v] for k in SCORED_TRUTH}
    t["yaw"] = t["yaw"] - t["yaw"][0]
    e["yaw"] = e["yaw"] - e["yaw"][0]
    m = paper_metrics(t, e)
    m["valid_fraction"] = float(v.mean())
    return m


class _Key:
    """Running figures of one key over the samples where truth and estimate are finite."""

    __slots__ = ("den", "max_err", "n", "num", "peak", "sum_sq")

    def __init__(self) -> None:
        self.n = 0
        self.max_err = self.sum_sq = self.num = self.den = self.peak = 0.0

    def add(self, t: np.ndarray, e: np.ndarray) -> None:
        keep = np.isfinite(t) & np.isfinite(e)
        if not keep.any():
            return
        t, err = t[keep], e[keep] - t[keep]
        above = np.abs(t) > FORCE_FLOOR
        self.n += int(t.size)
        self.max_err = max(self.max_err, float(np.max(np.abs(err))))
        self.sum_sq += float(np.sum(err**2))
        self.num += float(np.sum(err[above] ** 2))
        self.den += float(np.sum(t[above] ** 2))
        self.peak = max(self.peak, float(np.max(np.abs(t))))


class Scorer:
    """``score`` of a run given in blocks (module docstring)."""

    def __init__(self) -> None:
        self.rows = 0
        self.valid_rows = 0
        self.yaw0: tuple[float, float] | None = None  # truth, estimate at the first valid row
        self.keys = {k: _Key() for k in SCORED_TRUTH}

    def add(self, truth: dict, est: dict, valid: np.ndarray) -> None:
        v = np.asarray(valid) == 1
        self.rows += int(v.size)
        if not v.any():
            return
        self.valid_rows += int(v.sum())
        for k in SCORED_TRUTH:
            t, e = np.asarray(truth[k], dtype=np.float64)[v], np.asarray(est[k], np.float64)[v]
            if k == "yaw":
                if self.yaw0 is None:
                    self.yaw0 = (float(t[0]), float(e[0]))
                t, e = t - self.yaw0[0], e - self.yaw0[1]
            self.keys[k].add(contact_truth(k, t), e)

    def result(self) -> dict[str, float]:
        if not self.valid_rows:
            return {}
        out: dict[str, float] = {}
        for key, scale, name in _MAX_ERR:
            if self.keys[key].n:
                out[name] = self.keys[key].max_err * scale
        for q in ("fx", "fy"):
            self._forces(q, out)
        worst = None
        for w in WHEELS:
            s = self.keys[f"fz_{w}"]
            if s.n:
                out[f"fz_max_abs_err_daN_{w}"] = e = s.max_err / 10.0  # N -> daN
                worst = e if worst is None else max(worst, e)
        if worst is not None:
            out["fz_max_abs_err_daN"] = worst
        worst = None
        for w in WHEELS:
            s = self.keys[f"torque_{w}"]
            if s.n:
                out[f"torque_rms_err_{w}"] = rms = math.sqrt(s.sum_sq / s.n)
                out[f"torque_max_abs_err_{w}"] = s.max_err
                worst = rms if worst is None else max(worst, rms)
        if worst is not None:
            out["torque_rms_err"] = worst
        out["valid_fraction"] = self.valid_rows / self.rows
        return out

    def _forces(self, q: str, out: dict[str, float]) -> None:
        """As ``tools.rig.metrics._force_metrics`` from the running sums."""
        stats = [(w, self.keys[f"{q}_{w}"]) for w in WHEELS if self.keys[f"{q}_{w}"].n]
        if not stats:
            return
        num = sum(s.num for _, s in stats)
        den = sum(s.den for _, s in stats)
        rel = {w: s.max_err / s.peak for w, s in stats if s.peak > FORCE_FLOOR}
        for w, r in rel.items():
            out[f"{q}_peak_rel_err_{w}"] = r
        out[f"{q}_max_abs_err_N"] = max(s.max_err for _, s in stats)
        if rel:
            out[f"{q}_peak_rel_err"] = max(rel.values())
        if den > 0.0:
            out[f"{q}_rel_rms_err"] = math.sqrt(num / den)
