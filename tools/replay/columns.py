"""The columns of the replay's ``estimates.csv``, their units, and the quality of each estimate.

Columns, in this order (every cell a number, so any CSV reader takes the file as it is):

    t          [s] cycle time after the log's first frame (segments keep their offset)
    valid      1 where the dependent estimates were sent valid (ECU_STATUS), else 0
    est_<key>  the estimate as sent (NaN where sent invalid), unit of its DBC signal
    ref_<name> a mapping's ``[reference]`` signal, in SI units
    segment    index of the log segment (the ECU is re-initialised at each)
    q_<key>    the ECU's quality of est_<key> that cycle (EST_QUALITY Q_*): 0 VALID,
               1 DEGRADED, 2 INVALID
    sigma_<k>  the ekf's stated 1-sigma of est_<k> (``ecu.observer.sigma``; about 68 % of
               the errors within it), NaN in the other modes; <k> over ``SIGMAS``

``<key>`` runs over ``EST_KEYS``; ``q_yaw`` is Q_YAW_ANGLE. The units are stated in
the sidecar ``estimates.units.json`` (``units_doc``), not in the CSV: a units row or a
comment line would break the readers that take the first row as the header.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from vecu.ecu.runtime import iomap as io
from vecu.tools.rig.run_recorder import ESTIMATES, SIGMAS

EST_KEYS = (*ESTIMATES, "yaw")  # the replay's estimates: what the ECU sends, and the yaw angle
UNITS_NAME = "estimates.units.json"
QUALITY_CODES = {0: "VALID", 1: "DEGRADED", 2: "INVALID"}
# estimate key -> its signal in EST_QUALITY (Q_<name>): the estimate's own signal name
QUALITY_OF: dict[str, str] = {
    **{k: sig for k, (_msg, sig) in ESTIMATES.items()},
    "yaw": "YAW_ANGLE",
}
_EST_SIGNALS: dict[str, tuple[str, str]] = {**ESTIMATES, "yaw": ("EST_VEHICLE_ANGLES", "YAW_ANGLE")}
_DESCRIPTIONS = {
    "vx": "longitudinal speed",
    "vy": "lateral speed",
    "yaw_rate": "yaw rate",
    "sideslip": "sideslip angle",
    "yaw": "yaw angle, unwrapped (YAW_ANGLE + 2 pi YAW_TURNS)",
    "torque": "resultant wheel torque",
    "fx": "longitudinal tire force",
    "fy": "lateral tire force",
    "fz": "vertical tire load",
}


def quality_slots(est_keys: Sequence[str], io_map: np.ndarray) -> np.ndarray:
    """Value slots (in the output codec's ``values``) of the quality of each estimate."""
    order = io.QUALITY_ORDER
    return np.array([io_map[io.O_Q + order.index(QUALITY_OF[k])] for k in est_keys], np.intp)


def header(est_keys: Sequence[str], ref_names: Sequence[str]) -> list[str]:
    est = [f"est_{k}" for k in est_keys]
    refs = [f"ref_{k}" for k in ref_names]
    sigma = [f"sigma_{k}" for k in SIGMAS]
    return ["t", "valid", *est, *refs, "segment", *[f"q_{k}" for k in est_keys], *sigma]


def _describe(key: str) -> str:
    base, _, wheel = key.rpartition("_")
    if wheel in io.WHEELS and base in _DESCRIPTIONS:
        return f"{_DESCRIPTIONS[base]}, {wheel} wheel"
    return _DESCRIPTIONS.get(key, key)


def units_doc(est_keys: Sequence[str], ref_units: Mapping[str, str], db) -> dict:
    """``estimates.units.json``: each column's unit and meaning; ``db`` is the output DBC's
    cantools database (the estimates' units are its signals' units, N.m written N m)."""
    cols: dict[str, dict[str, str]] = {
        "t": {"unit": "s", "description": "cycle time after the log's first frame"},
        "valid": {"unit": "1", "description": "1 where the dependent estimates were valid"},
    }
    for k in est_keys:
        msg, sig = _EST_SIGNALS[k]
        unit = db.get_message_by_name(msg).get_signal_by_name(sig).unit or "1"
        cols[f"est_{k}"] = {"unit": unit.replace(".", " "), "description": _describe(k)}
    for name, unit in ref_units.items():
        cols[f"ref_{name}"] = {"unit": unit or "1", "description": "mapping reference, SI"}
    cols["segment"] = {"unit": "1", "description": "log segment (ECU re-initialised at each)"}
    codes = ", ".join(f"{c} {n}" for c, n in QUALITY_CODES.items())
    for k in est_keys:
        what = f"quality of est_{k} (Q_{QUALITY_OF[k]}): {codes}"
        cols[f"q_{k}"] = {"unit": "code", "description": what}
    for k in SIGMAS:  # the ekf's stated 1-sigma (ecu.observer.sigma): NaN in the other modes
        unit = cols[f"est_{k}"]["unit"] if f"est_{k}" in cols else "1"
        what = f"stated 1-sigma of est_{k} (ekf mode; about 68 % of errors within it)"
        cols[f"sigma_{k}"] = {"unit": unit, "description": what}
    names = {str(c): n for c, n in QUALITY_CODES.items()}
    return {"file": "estimates.csv", "quality_codes": names, "columns": cols}
