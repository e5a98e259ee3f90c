"""``build_report``: data -> BO -> scores -> figures -> page, for ``vecu report`` and ``vecu run``.

Files written into the output folder (default ``RUN/report`` for a run folder, ``<log>-report``
next to a log): ``figures/*.png`` (``figures.FIGURES``), ``report.md``, ``report.html``
and ``metrics.json`` (``{"uio": {...}, "bo": {...}}``, the numbers of the table).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from plant import scenarios
from tools.embedded import observer_params_for
from tools.report.figures import make_figures
from tools.report.openloop import open_loop
from tools.report.page import table_rows, write_html, write_markdown
from tools.report.rundata import load_run
from tools.report.score import score


@dataclass
class Report:
    out_dir: Path
    figures: dict[str, Path]
    markdown: Path
    html: Path
    metrics: dict[str, float]
    bo_metrics: dict[str, float]


def params_of(meta: dict) -> str:
    if meta.get("params"):
        return str(meta["params"])
    name = meta.get("scenario")
    if name in scenarios.names():
        return observer_params_for(scenarios.load(name).vehicle)
    return "cr_vehicle2"


def default_out(run: Path) -> Path:
    return run / "report" if run.is_dir() else run.with_name(f"{run.stem}-report")


def build_report(run: str | Path, out_dir: str | Path | None = None, params: str | None = None):
    run = Path(run)
    data = load_run(run)
    out = Path(out_dir) if out_dir else default_out(run)
    params = params or params_of(data.meta)
    bo = open_loop(data, params)
    uio_m = score(data.truth, data.est, data.valid)
    bo_m = score(data.truth, bo, data.valid)
    meta = data.meta
    what = (
        f"{meta['scenario']} on the {meta.get('model', '?')} plant, {meta.get('sensors', '?')} "
        f"sensors, seed {meta.get('seed', '?')}, {meta.get('mode', '?')} observer"
        if "scenario" in meta
        else run.name
    )
    title = f"vecu report: {what}"
    figures = make_figures(data, bo, out / "figures", what)
    meta_lines = [
        f"source: {run}",
        f"{data.t.size} ECU cycles ({data.t.size * 0.01:.2f} s), observer parameters {params}",
        "reference = the plant's ground truth; UIO = the ECU's estimates as sent on the bus; "
        "rows scored where the estimates were valid",
    ]
    rows = table_rows(uio_m, bo_m)
    md, page = out / "report.md", out / "report.html"
    write_markdown(md, title, meta_lines, rows, figures)
    write_html(page, title, meta_lines, rows, figures)
    (out / "metrics.json").write_text(json.dumps({"uio": uio_m, "bo": bo_m}, indent=2))
    return Report(out, figures, md, page, uio_m, bo_m)
