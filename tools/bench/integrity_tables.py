"""The integrity bench's tables: Markdown of a result (``docs/INTEGRITY.md``) and the README block.

``summary_table``: one row per (fault, mode), worst over scenarios and vehicles;
``reference_table``: the false alarms of the fault-free runs; ``markdown`` the whole page
with every run; ``update_readme`` fills the README between ``BEGIN`` and ``END``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vecu.tools.bench.integrity_verdict import FIGURES, NONE, TOLERANCE
from vecu.tools.cli.fileio import check_output_file, write_text

BEGIN, END = "<!-- integrity:begin -->", "<!-- integrity:end -->"


# --- the tables ----------------------------------------------------------------------------
def _cells(result: dict[str, Any], fault: str, mode: str) -> list[dict[str, Any]]:
    return [r for r in result["rows"] if r["fault"] == fault and r["mode"] == mode]


def _worst(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return max(vals) if vals else None


def summary(result: dict[str, Any], fault: str, mode: str) -> dict[str, Any]:
    """One (fault, mode) over scenarios and vehicles: counts, worst time, worst ratios, MISSes."""
    cells = [r for r in _cells(result, fault, mode) if not r.get("error")]
    det = [r for r in cells if r["detect_s"] is not None]
    misses = {k: sum(k in r["misses"] for r in cells) for k, _ in FIGURES}
    return {"cells": len(cells), "errors": len(_cells(result, fault, mode)) - len(cells),
            "detected": len(det), "worst_detect_s": _worst(r["detect_s"] for r in det),
            "blame_right": sum(bool(r["blame_right"]) for r in det),
            "worst_ratio": {k: _worst(r["ratio"][k] for r in cells) for k, _ in FIGURES},
            "misses": {k: n for k, n in misses.items() if n}}  # fmt: skip


def _modes(result: dict[str, Any]) -> list[str]:
    return [m for m in result["settings"]["modes"] if any(r["mode"] == m for r in result["rows"])]


def summary_table(result: dict[str, Any]) -> str:
    """One row per (fault, mode), worst over scenarios and vehicles; bold: a ratio with a MISS."""
    title = dict(FIGURES)
    head = ["fault", "mode", "detected", "worst t s", "blame right"]
    head += [f"{t} x" for _, t in FIGURES] + ["MISS"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for fault in result["settings"]["faults"]:
        for mode in _modes(result):
            s = summary(result, fault, mode)
            n, d = s["cells"], s["detected"]
            row = [fault, mode, f"{d}/{n}", _fmt(s["worst_detect_s"]), f"{s['blame_right']}/{d}"]
            for k, _t in FIGURES:
                text = _fmt(s["worst_ratio"][k])
                row.append(f"**{text}**" if k in s["misses"] else text)
            miss = [f"{title[k]} {c}/{n}" for k, c in s["misses"].items()]
            miss += [f"{s['errors']} failed"] if s["errors"] else []
            lines.append("| " + " | ".join([*row, ", ".join(miss) or "-"]) + " |")
    return "\n".join(lines)


def reference_table(result: dict[str, Any]) -> str:
    """False alarms of the fault-free runs per mode (worst over scenarios and vehicles)."""
    lines = ["| mode | fault-free runs | SENSOR_FAULT, share of cycles | "
             "not VALID beyond start-up, worst estimate |", "|---|---|---|---|"]  # fmt: skip
    for mode in _modes(result):
        refs = [r for r in _cells(result, NONE, mode) if not r.get("error")]
        fa = _worst(r["false_alarm_share"] for r in refs)
        nv = max(((v, k) for r in refs for k, v in r["not_valid_share"].items()), default=None)
        worst = "-" if nv is None else _share(nv[0]) + (f" ({nv[1]})" if nv[0] else "")
        lines.append(f"| {mode} | {len(refs)} | {_share(fa)} | {worst} |")
    return "\n".join(lines)


def _share(v: float | None) -> str:
    return "-" if v is None else ("0" if v == 0 else f"{v:.1e}")


def _fmt(v: float | None, fmt: str = "{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _seeds_text(st: dict[str, Any]) -> str:
    seeds = st.get("seeds", [st.get("seed", 0)])
    return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {', '.join(map(str, seeds))}"


def _settings_text(result: dict[str, Any]) -> str:
    st = result["settings"]
    commit = (st.get("commit") or "?")[:10] + (" + local changes" if st.get("dirty") else "")
    vehicles = ", ".join(map(str, st["vehicles"]))
    return (f"Scenarios {', '.join(st['scenarios'])}; vehicles {vehicles}; multi-body plant, "
            f"realistic sensors, {_seeds_text(st)}, faults from 2 s; commit {commit}. Ratio: a "
            "figure over what was sent VALID, faulty / fault-free run; bold: above "
            f"{TOLERANCE:g}x and the SPEC goal in some cell (MISS, cells counted).")  # fmt: skip


def markdown(result: dict[str, Any]) -> str:
    parts = ["# Integrity under the sensor fault catalogue", "",
             "Generated by `python -m vecu.tools.bench.integrity`; do not edit by hand. "
             + _settings_text(result), "", "## Per fault and mode", "", summary_table(result),
             "", "## Fault-free runs: false alarms", "", reference_table(result), "",
             "## Every run", ""]  # fmt: skip
    head = ["fault", "scenario", "vehicle", "mode", "t s", "blamed", "right", "VALID after onset"]
    parts += ["| " + " | ".join([*head, "MISS"]) + " |", "|" + "---|" * (len(head) + 1)]
    for r in result["rows"]:
        if r["fault"] == NONE:
            continue
        if r.get("error"):
            parts.append(f"| {r['fault']} | {r['scenario']} | {r['vehicle']} | {r['mode']} | "
                         f"error: {r['error']} |||||")  # fmt: skip
            continue
        avail = min(r["availability"].items(), key=lambda kv: kv[1])
        row = [r["fault"], r["scenario"], str(r["vehicle"]), r["mode"], _fmt(r["detect_s"]),
               " ".join(r["blamed"]) or "-", {True: "yes", False: "no"}.get(r["blame_right"], "-"),
               f"min {avail[1]:.2f} ({avail[0]})", ", ".join(r["misses"]) or "-"]  # fmt: skip
        parts.append("| " + " | ".join(row) + " |")
    return "\n".join(parts) + "\n"


def render_readme(result: dict[str, Any]) -> str:
    """The README's integrity block (between the markers) for ``result``."""
    return "\n".join([BEGIN, "Produced by `python -m vecu.tools.bench.integrity` (every run: "
                      "docs/INTEGRITY.md). " + _settings_text(result), "", summary_table(result),
                      "", reference_table(result), END])  # fmt: skip


def update_readme(path: str | Path, result: dict[str, Any] | None) -> None:
    """Replace the README's block with ``result``'s (None: only check that it can be)."""
    text = Path(path).read_text(encoding="utf-8")
    if BEGIN not in text or END not in text.split(BEGIN, 1)[1]:
        raise ValueError(f"{path} has no {BEGIN} ... {END} block to fill")
    head, rest = text.split(BEGIN, 1)
    if result is None:
        check_output_file(path, "--readme")
    else:
        write_text(path, head + render_readme(result) + rest.split(END, 1)[1])
