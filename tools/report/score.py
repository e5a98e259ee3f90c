"""Scoring of a run for the report, exactly as ``tools.embedded`` scores it.

Only rows where the dependent estimates were sent valid count; the yaw angle (an open-loop
integral, erratum 8) is scored from the first valid row, both series shifted to start at 0
there, as the paper's figure does. The metrics are ``tools.metrics.paper_metrics``; the
open-loop model (BO) is scored on the same rows, so the two columns of the report compare.
"""

from __future__ import annotations

import numpy as np

from tools.embedded import SCORED_TRUTH
from tools.metrics import paper_metrics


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
