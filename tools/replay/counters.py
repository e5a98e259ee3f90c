"""The ECU's counters over a replay of several segments, in words a reader understands.

The ECU is re-initialised at each segment of a log (``ObserverEcu.reset`` clears its
counters too), so the replay adds up each segment's ``ObserverEcu.counters()``: counts are
summed, worst-case figures (``max_*``, ``worst_*``) take the maximum, and state snapshots
(ages, flags, "until" cycles, the last clock) keep the last segment's value. Any counter the
ECU adds later is a count, and summed, unless its name says otherwise.

``readable`` renames for the summary: the E2E receiver state of each input message gets the
names of ``ecu.com.e2e`` (its state as NODATA/INIT/VALID/INVALID, the verdict counts as OK,
REPEATED, ...; the internal bit histories are left out) instead of column numbers, and the
worst output round-trip error is given in LSB (``max_quant_err_lsb``, at most 0.5 by design)
instead of parts per million of an LSB.
"""

from __future__ import annotations

from vecu.ecu.com import e2e

_LAST = {
    "foreign_until",
    "tx_degraded_until",
    "last_step_ns",
    "valid_mask",
    "outputs_valid",
    "recovery_left",
    "last_now_ns",
    "converged",
    "coast_left",
    "frozen",
}
_LAST_PREFIXES = ("age_", "rx_this_cycle_")
_RX_COLUMNS = {v: n for n, v in vars(e2e).items() if n.startswith("RX_") and isinstance(v, int)}
_RX_HIDDEN = ("RX_OK_HIST", "RX_ERR_HIST", "RX_HIST_LEN")


def _kind(key: str) -> str:
    if key.startswith(("max_", "worst_")):
        return "max"
    if key in _LAST or key.startswith(_LAST_PREFIXES):
        return "last"
    return "sum"


def merge(total: dict | None, seg: dict) -> dict:
    """``total`` with one more segment's counters ``seg`` added (``total`` None: a copy)."""
    if total is None:
        return _copy(seg)
    out = dict(total)
    for key, v in seg.items():
        if key == "e2e":
            out["e2e"] = {m: _merge_rx(total["e2e"].get(m, {}), cols) for m, cols in v.items()}
            continue
        old = total.get(key, 0)
        kind = _kind(key)
        out[key] = v if kind == "last" else (max(old, v) if kind == "max" else old + v)
    return out


def _copy(seg: dict) -> dict:
    out = dict(seg)
    out["e2e"] = {m: dict(c) for m, c in seg.get("e2e", {}).items()}
    return out


def _merge_rx(old: dict, new: dict) -> dict:
    out = {}
    for col, v in new.items():
        name = _RX_COLUMNS.get(int(col), "")
        out[col] = old.get(col, 0) + v if name.startswith("RX_N_") else v
    return out


def rx_named(cols: dict) -> dict:
    """One message's E2E receiver columns under ``ecu.com.e2e``'s names."""
    out: dict = {}
    for col, v in cols.items():
        name = _RX_COLUMNS.get(int(col))
        if name is None:
            out[str(col)] = v
        elif name in _RX_HIDDEN:
            continue
        elif name == "RX_SM_STATE":
            out["state"] = e2e.STATE_NAMES[v] if 0 <= v < len(e2e.STATE_NAMES) else v
        elif name.startswith("RX_N_"):
            out[name[5:]] = v
        else:
            out[name[3:].lower()] = v
    return out


def readable(counters: dict) -> dict:
    out = {}
    for key, v in counters.items():
        if key == "e2e":
            out["e2e"] = {m: rx_named(cols) for m, cols in v.items()}
        elif key == "max_quant_err_ppm":
            out["max_quant_err_lsb"] = round(v / 1e6, 6)
        else:
            out[key] = v
    return out
