"""Scores of every fitted model part on a set of runs (the training set and the test set).

Each part is scored alone, on the truth of its inputs (the errors do not chain):
    suspension   roll, pitch: RMS error [rad] of the filters on the truth accelerations
    loads        Fz: RMS and max |error| [N], pooled over the four wheels, on the truth
                 accelerations (``loads.predict``, against the truth ``loads.LEAD`` later)
    tire         Fx, Fy: RMS error [N] and relative RMS error (over samples whose |truth|
                 exceeds 300 N, as the SPEC 5 metric) on the truth slips, loads and roll
Rows: the scored rows of every run (complete truth, after the warm-up).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.tools.identify.loads import LoadFit, ahead, predict, scored_rows
from vecu.tools.identify.suspension import SuspensionFit, tilt_error
from vecu.tools.identify.table import RunTable
from vecu.tools.identify.tire_ekf import force_errors, samples

KEYS = ("roll_rms", "pitch_rms", "fz_rms", "fz_max", "fx_rms", "fx_rel", "fy_rms", "fy_rel")


def score(
    tables: Sequence[RunTable],
    base: VehicleParams,
    susp: SuspensionFit,
    loads: LoadFit,
    tire: dict[str, float],
) -> dict[str, float]:
    """The scores of ``KEYS`` pooled over ``tables`` (NaN for an empty set), and ``rows``."""
    out = dict.fromkeys(KEYS, float("nan"))
    rows = sum(int(scored_rows(tb).sum()) for tb in tables)
    out["rows"] = float(rows)
    if rows == 0:
        return out
    tilt = tilt_error(tables, susp)
    out["roll_rms"], out["pitch_rms"] = tilt["roll"], tilt["pitch"]
    errs = []
    for tb in tables:  # the load model predicts the next cycle's load (loads.LEAD)
        ok, later = ahead(tb)
        errs.append((predict(tb, susp, loads) - later)[ok])
    e = np.concatenate(errs)
    out["fz_rms"] = float(np.sqrt(np.mean(e**2)))
    out["fz_max"] = float(np.abs(e).max())
    out.update(force_errors(samples(tables, base, loads.coef[:, 0]), tire))
    return out


def score_runs(
    tables: Sequence[RunTable],
    base: VehicleParams,
    susp: SuspensionFit,
    loads: LoadFit,
    tire: dict[str, float],
) -> dict[str, dict[str, float]]:
    """``score`` of each run alone, by run name."""
    return {tb.name: score([tb], base, susp, loads, tire) for tb in tables}
