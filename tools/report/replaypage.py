"""The report of a ``vecu replay`` folder: figures, a page (Markdown, HTML) and ``report.json``.

No truth comparison: a replay folder has no ground truth, and the page says so (an own log's
truth frames were scored by ``vecu replay`` itself: its ``summary.json`` metrics are shown
as they are). The page lists what was replayed, the inputs seen (rates), the share of cycles
each estimate was VALID / DEGRADED / INVALID, and the figures (``replayfigs``).
``report.json``: ``{"truth": false, "quality_share": {est: {valid, degraded, invalid}},
"metrics": summary metrics or null}``. Written through the caller's ``OutputDir``.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from vecu.tools.report.page import ROWS, fmt
from vecu.tools.report.replaydata import ReplayData

NO_TRUTH = (
    "No truth comparison: a replay folder holds no ground truth (another car's log has none). "
    "The estimates are shown as the ECU sent them; NaN (gaps in the curves) where sent invalid."
)


def meta_lines(data: ReplayData) -> list[str]:
    m = data.meta
    n = data.rows
    lines = [f"source: {data.source}"]
    if m:
        lines.append(
            f"log {m.get('log', '?')}, mapping {m.get('mapping') or 'none (our bus)'}, "
            f"parameters {m.get('params', '?')}, {m.get('mode', '?')} observer"
        )
        seg = (m.get("segments") or {}).get("count", 1)
        lines.append(
            f"{m.get('cycles', n)} ECU cycles ({float(m.get('duration_s', n * 0.01)):.2f} s of "
            f"log, {seg} segment{'s' if seg != 1 else ''}), estimates valid "
            f"{100 * float(m.get('valid_fraction', 0.0)):.1f} % of cycles"
        )
        for w in m.get("warnings") or []:
            lines.append(f"warning of the replay: {w}")
    else:
        lines.append(f"{n} ECU cycles; no summary.json in the folder")
    if not data.inputs:
        lines.append(
            "the input frames fed to the ECU are not in the folder (vecu replay --with-inputs "
            "writes them into ecu.log); the inputs table is from summary.json"
        )
    w = data.curves.width
    if w > 1:
        lines.append(
            f"figures: each stretch of {w} cycles ({w * 0.01:g} s) drawn as its minimum and "
            "maximum, the quality image as the worst code of each column (the shares use "
            "every cycle)"
        )
    return lines


def input_rows(data: ReplayData) -> list[tuple[str, str, str, str, str]]:
    rows = []
    for label, d in (data.meta.get("inputs") or {}).items():
        if isinstance(d, dict):
            rows.append((label, ", ".join(d.get("inputs") or []) or "-",
                         str(d.get("frames", "-")), fmt(d.get("rate_hz")),
                         "yes" if d.get("partial") else "no"))  # fmt: skip
    return rows


def quality_rows(shares: dict) -> list[tuple[str, str, str, str]]:
    return [(f"est_{k}", *[f"{100 * s[n]:.1f}" for n in ("valid", "degraded", "invalid")])
            for k, s in shares.items()]  # fmt: skip


def metric_rows(metrics: dict | None) -> list[tuple[str, str, str]]:
    if not metrics:
        return []
    return [(label, unit, fmt(metrics[k])) for k, (label, unit) in ROWS.items() if k in metrics]


INPUT_HEAD = ("input stream", "observer inputs", "frames", "rate [Hz]", "partial")
QUALITY_HEAD = ("estimate", "VALID %", "DEGRADED %", "INVALID %")
METRIC_HEAD = ("metric", "unit", "value")


def _tables(data: ReplayData, shares: dict):
    out = []
    if data.meta.get("inputs"):
        out.append(("Inputs seen in the log", INPUT_HEAD, input_rows(data)))
    if shares:
        out.append(("Quality of each estimate (share of cycles)", QUALITY_HEAD,
                    quality_rows(shares)))  # fmt: skip
    else:
        note = "estimates.csv has no q_* columns (written by an older vecu replay)"
        out.append(("Quality of each estimate", ("note",), [(note,)]))
    if data.meta.get("metrics"):
        title = "Scored by vecu replay against the log's truth frames (summary.json)"
        out.append((title, METRIC_HEAD, metric_rows(data.meta["metrics"])))
    return out


def write_markdown(path: Path, title: str, data: ReplayData, shares: dict, figures: dict) -> None:
    out = [f"# {title}", ""]
    out += [f"- {line}" for line in meta_lines(data)]
    out += ["", NO_TRUTH, ""]
    for name, head, rows in _tables(data, shares):
        out += [f"## {name}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
        out.append("")
    out += ["## Figures", ""]
    for stem, p in figures.items():
        out += [f"![{stem}]({p.parent.name}/{p.name})", ""]
    path.write_text("\n".join(out))


def write_html(path: Path, title: str, data: ReplayData, shares: dict, drawn: dict) -> None:
    e = html.escape
    parts = [
        '<!DOCTYPE html>\n<html><head><meta charset="utf-8">',
        f"<title>{e(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:3px 8px}"
        "img{max-width:100%}</style></head><body>",
        f"<h1>{e(title)}</h1><ul>",
        *[f"<li>{e(line)}</li>" for line in meta_lines(data)],
        f"</ul><p>{e(NO_TRUTH)}</p>",
    ]
    for name, head, rows in _tables(data, shares):
        parts.append(f"<h2>{e(name)}</h2><table><tr>")
        parts += [f"<th>{e(h)}</th>" for h in head]
        parts.append("</tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
        parts.append("</table>")
    parts.append("<h2>Figures</h2>")
    for stem, p in drawn.items():
        b64 = base64.b64encode(p.read_bytes()).decode("ascii")
        parts.append(f'<figure><img alt="{e(stem)}" src="data:image/png;base64,{b64}">')
        parts.append(f"<figcaption>{e(stem)}</figcaption></figure>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts))
