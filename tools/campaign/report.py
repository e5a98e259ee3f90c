"""``vecu campaign report DIR``: one HTML page from a campaign's ``results.parquet``.

The page (``DIR/report/index.html``, figures embedded as PNG, so it is one file to send):
    - the runs: how many, how many could not run (with their error), wall time;
    - the table against the paper's figures: per mode, the median, 95th percentile and worst
      of each metric the paper publishes (``tools.rig.metrics.PAPER_FIGURES``), beside them;
    - for each headline metric (``tools.rig.metrics.HEADLINE``) box plots of its distribution
      per mode, per scenario and per vehicle;
    - the worst runs of each headline metric, each with the ``vecu run ...`` line that redoes
      it alone (bit for bit the same estimates).
Matplotlib's Agg backend; the page is written under a temporary name and renamed into place.
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from vecu.tools.campaign.store import RESULTS, read_rows
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.outdir import OutputDir
from vecu.tools.cli.summary import LABELS
from vecu.tools.rig.metrics import HEADLINE, PAPER_FIGURES

GROUPS = (("mode", "mode"), ("scenario", "scenario"), ("vehicle_run", "vehicle"))
CSS = """body{font-family:sans-serif;margin:2em;max-width:80em}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}td.l{text-align:left}code{font-size:90%}
.bad{color:#b00;font-weight:bold}"""


def _label(key: str) -> str:
    name, unit = LABELS.get(key, (key, ""))
    return f"{name} [{unit}]" if unit and unit != "-" else name


def _values(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    v = [r.get(key) for r in rows]
    return np.array([x for x in v if isinstance(x, int | float) and math.isfinite(x)], float)


def _group_label(row: dict[str, Any], col: str) -> str:
    v = row.get(col)
    if col == "scenario" and isinstance(v, str):
        return Path(v).stem if v.endswith(".toml") else v
    return "-" if v in (None, "") else str(v)


def _figure(rows: list[dict[str, Any]], key: str) -> str | None:
    """Box plots of ``key`` per mode, scenario and vehicle, as a base64 PNG (None: no data)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not _values(rows, key).size:
        return None
    fig, axes = plt.subplots(1, len(GROUPS), figsize=(13, 3.4), squeeze=False)
    for ax, (col, title) in zip(axes[0], GROUPS, strict=True):
        labels = sorted({_group_label(r, col) for r in rows})
        data = [_values([r for r in rows if _group_label(r, col) == g], key) for g in labels]
        keep = [(g, d) for g, d in zip(labels, data, strict=True) if d.size]
        if keep:
            ax.boxplot([d for _, d in keep], tick_labels=[g for g, _ in keep], showfliers=True)
        ax.set_title(f"per {title}", fontsize=10)
        ax.tick_params(axis="x", labelrotation=20, labelsize=8)
        if key in PAPER_FIGURES:
            ax.axhline(PAPER_FIGURES[key], color="tab:red", lw=1, ls="--", label="paper")
    axes[0][0].set_ylabel(_label(key), fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.1f}"


def _paper_table(rows: list[dict[str, Any]]) -> list[str]:
    keys = list(PAPER_FIGURES)
    head = "".join(f"<th>{html.escape(_label(k))}</th>" for k in keys)
    out = [f"<table><tr><th>mode</th><th>runs</th><th>figure</th>{head}</tr>"]
    for mode in sorted({r.get("mode", "") for r in rows}):
        sub = [r for r in rows if r.get("mode") == mode]
        for name, fn in (("median", np.median), ("p95", lambda a: np.percentile(a, 95)),
                         ("worst", np.max)):  # fmt: skip
            cells = []
            for k in keys:
                v = _values(sub, k)
                x = float(fn(v)) if v.size else math.nan
                cls = ' class="bad"' if math.isfinite(x) and x > PAPER_FIGURES[k] else ""
                cells.append(f"<td{cls}>{_fmt(x)}</td>")
            out.append(f"<tr><td class=l>{html.escape(mode)}</td><td>{len(sub)}</td>"
                       f"<td class=l>{name}</td>{''.join(cells)}</tr>")  # fmt: skip
    paper = "".join(f"<td>{_fmt(PAPER_FIGURES[k])}</td>" for k in keys)
    out.append(f"<tr><td class=l colspan=3>paper's figures (Callas)</td>{paper}</tr></table>")
    return out


def _worst(rows: list[dict[str, Any]], key: str, n: int) -> list[str]:
    have = [r for r in rows if isinstance(r.get(key), int | float) and math.isfinite(r[key])]
    have.sort(key=lambda r: r[key], reverse=True)
    if not have:
        return []
    out = [f"<h3>worst {min(n, len(have))}: {html.escape(_label(key))}</h3><table>",
           "<tr><th>value</th><th>mode</th><th>scenario</th><th>vehicle</th><th>seed</th>"
           "<th>draw</th><th>re-run alone</th></tr>"]  # fmt: skip
    for r in have[:n]:
        out.append(
            f"<tr><td>{_fmt(r[key])}</td><td class=l>{html.escape(str(r.get('mode')))}</td>"
            f"<td class=l>{html.escape(_group_label(r, 'scenario'))}</td>"
            f"<td>{html.escape(_group_label(r, 'vehicle_run'))}</td><td>{r.get('seed')}</td>"
            f"<td class=l>{html.escape(str(r.get('vary') or '-'))}</td>"
            f"<td class=l><code>{html.escape(str(r.get('rerun', '')))}</code></td></tr>"
        )
    out.append("</table>")
    return out


def render(rows: list[dict[str, Any]], title: str, worst: int = 10) -> str:
    """The report page of ``rows`` (one per run)."""
    ok = [r for r in rows if not r.get("error")]
    bad = [r for r in rows if r.get("error")]
    wall = sum(float(r.get("wall_s") or 0.0) for r in rows)
    sim = sum(float(r.get("sim_s") or 0.0) for r in rows)
    parts = [f"<!doctype html><html><head><meta charset=utf-8><title>{html.escape(title)}"
             f"</title><style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>",
             f"<p>{len(rows)} runs: {len(ok)} scored, {len(bad)} could not run. "
             f"{sim:.0f} s simulated in {wall:.0f} s of worker time "
             f"({sim / wall if wall else 0:.1f}x real time per worker).</p>"]  # fmt: skip
    if bad:
        parts.append("<h2>runs that could not run</h2><table><tr><th>error</th><th>run</th></tr>")
        for r in bad[:50]:
            err, line = html.escape(str(r["error"])), html.escape(str(r.get("rerun")))
            parts.append(f"<tr><td class=l>{err}</td><td class=l><code>{line}</code></td></tr>")
        parts.append("</table>")
    parts.append("<h2>against the paper's figures</h2>")
    parts += _paper_table(ok)
    parts.append("<h2>distributions</h2>")
    for key in HEADLINE:
        png = _figure(ok, key)
        if png is not None:
            parts.append(f"<h3>{html.escape(_label(key))}</h3>"
                         f"<img alt='{key}' src='data:image/png;base64,{png}'>")  # fmt: skip
    parts.append("<h2>worst runs</h2>")
    for key in HEADLINE:
        parts += _worst(ok, key, worst)
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(folder: Path, out: Path | None = None, worst: int = 10) -> Path:
    """Write ``out`` (default ``folder/report``)/index.html from the campaign in ``folder``."""
    results = folder / RESULTS
    if not results.is_file():
        raise UserError(f"{folder}: no {RESULTS} here; give the folder a campaign wrote")
    rows = read_rows(results)
    if not rows:
        raise UserError(f"{results} holds no runs yet")
    target = out or folder / "report"
    with OutputDir(target, "--out", [(results, "DIR")]) as od:
        od.write_text("index.html", render(rows, f"vecu campaign: {folder.name}", worst))
        od.commit()
        return od.path / "index.html"
