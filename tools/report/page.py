"""The report page: the metrics table beside the paper's figures, and the figures.

``report.md`` links the PNGs (``figures/<name>.png``, relative); ``report.html`` is
self-contained (the PNGs embedded as base64 data URIs). The table has one row per metric:
this run's observer (named after its mode, ``observer_name``: EKF, UIO), the open-loop
model on the same rows (BO), the paper's figure (SPEC section 5,
``tools.rig.metrics.PAPER_TARGETS``) and whether the observer meets it. Numbers are printed with
4 significant digits (``fmt``).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from vecu.tools.rig.metrics import PAPER_TARGETS

# metric key -> (label, unit)
ROWS: dict[str, tuple[str, str]] = {
    "vx_max_abs_err": ("max |e Vx|", "m/s"),
    "vy_max_abs_err": ("max |e Vy|", "m/s"),
    "yaw_max_abs_err_deg": ("max |e yaw angle|", "deg"),
    "fx_rel_rms_err": ("Fx relative RMS error (pooled, |Fx| > 300 N)", "-"),
    "fy_rel_rms_err": ("Fy relative RMS error (pooled, |Fy| > 300 N)", "-"),
    "fz_max_abs_err_daN": ("max |e Fz| (worst wheel)", "daN"),
    "yaw_rate_max_abs_err": ("max |e yaw rate|", "rad/s"),
    "sideslip_max_abs_err_deg": ("max |e sideslip|", "deg"),
    "fx_max_abs_err_N": ("max |e Fx| (all wheels)", "N"),
    "fy_max_abs_err_N": ("max |e Fy| (all wheels)", "N"),
    "fx_peak_rel_err": ("Fx peak error / peak (worst wheel)", "-"),
    "fy_peak_rel_err": ("Fy peak error / peak (worst wheel)", "-"),
    "torque_rms_err": ("T RMS error (worst wheel)", "N m"),
    **{f"torque_rms_err_{w}": (f"T RMS error {w}", "N m") for w in ("FL", "FR", "RL", "RR")},
    "valid_fraction": ("cycles with valid estimates", "-"),
}
CAPTIONS = {
    "vx": "Vx", "vy": "Vy", "yaw": "yaw angle", "sideslip": "sideslip",
    "fx": "Fx (FL, RR)", "fy": "Fy (FL, RR)", "fz": "Fz (FL, RR)", "torque": "T (FL, RR)",
}  # fmt: skip
BO_NOTE = (
    "BO is the paper's open-loop two-track model (eq. 17) re-run by the report: started from "
    "the truth at the first row, driven by the true wheel torques and the measured "
    "steering-wheel angle of the run, 1 ms RK4 steps, loads from its own accelerations "
    "(tools/report/openloop.py). Its torque is the true one, so the T figure shows no BO."
)


def fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def table_rows(uio: dict, bo: dict) -> list[tuple[str, str, str, str, str, str]]:
    rows = []
    for key, (label, unit) in ROWS.items():
        if key not in uio:
            continue
        target = PAPER_TARGETS.get(key)
        met = "-" if target is None else ("yes" if uio[key] <= target else "no")
        # BO is driven by the true torques: its torque "error" is no result, so none is shown
        bo_v = None if key.startswith("torque_") else bo.get(key)
        rows.append((label, unit, fmt(uio[key]), fmt(bo_v), fmt(target), met))
    return rows


OBSERVER_NAMES = {"ekf": "EKF", "paper": "UIO", "extended": "UIO extended"}  # by mode


def observer_name(mode: object) -> str:
    """What a run's estimates are called in its report: the mode's observer."""
    return OBSERVER_NAMES.get(str(mode), "observer")


def head(observer: str = "UIO") -> tuple[str, ...]:
    return ("metric", "unit", f"{observer} (this run)", "BO (this run)", "paper (SPEC 5)", "met")


def write_markdown(
    path: Path, title: str, meta_lines: list[str], rows, figures: dict, observer: str = "UIO"
) -> None:
    cols = head(observer)
    out = [f"# {title}", ""]
    out += [f"- {line}" for line in meta_lines]
    out += ["", "## Accuracy beside the paper's figures", ""]
    out.append("| " + " | ".join(cols) + " |")
    out.append("|" + "---|" * len(cols))
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    out += ["", BO_NOTE, "", "## Figures", ""]
    for stem, p in figures.items():
        out += [f"![{CAPTIONS.get(stem, stem)}]({p.parent.name}/{p.name})", ""]
    path.write_text("\n".join(out))


def write_html(
    path: Path, title: str, meta_lines: list[str], rows, figures: dict, observer: str = "UIO"
) -> None:
    e = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html><head><meta charset="utf-8">',
        f"<title>{e(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:3px 8px}"
        "td.n{text-align:right}img{max-width:100%}</style></head><body>",
        f"<h1>{e(title)}</h1><ul>",
        *[f"<li>{e(line)}</li>" for line in meta_lines],
        "</ul><h2>Accuracy beside the paper's figures</h2><table><tr>",
        *[f"<th>{e(h)}</th>" for h in head(observer)],
        "</tr>",
    ]
    for r in rows:
        cells = [f"<td>{e(r[0])}</td><td>{e(r[1])}</td>"]
        cells += [f'<td class="n">{e(c)}</td>' for c in r[2:5]]
        cells.append(f"<td>{e(r[5])}</td>")
        parts.append("<tr>" + "".join(cells) + "</tr>")
    parts += ["</table>", f"<p>{e(BO_NOTE)}</p>", "<h2>Figures</h2>"]
    for stem, p in figures.items():
        b64 = base64.b64encode(p.read_bytes()).decode("ascii")
        cap = e(CAPTIONS.get(stem, stem))
        parts.append(f'<figure><img alt="{cap}" src="data:image/png;base64,{b64}">')
        parts.append(f"<figcaption>{cap}</figcaption></figure>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts))
