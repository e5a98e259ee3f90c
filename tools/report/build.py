"""``build_report``: data -> BO -> scores -> figures -> page, for ``vecu report`` and ``vecu run``.

Files written into the output folder (default ``RUN/report`` for a run folder, ``<log>-report``
next to a log): ``figures/*.png`` (``figures.FIGURES``), ``report.md``, ``report.html``
and ``metrics.json`` (``{"uio": {...}, "bo": {...}}``, the numbers of the table; standard
JSON, a figure that cannot be computed is null).

Writing is safe (``tools.cli.fileio``): the output folder is checked before the work and locked
while it is written; the figures are drawn into a temporary folder beside ``figures/`` and the
pages into temporary files, and all of them replace the old ones only when everything was
drawn, so a failure leaves the previous report whole.

A ``vecu replay`` folder (``replaydata.is_replay_folder``) gets its own report, written the
same safe way: figures of the estimates, references, inputs and quality (``replayfigs``),
the page without a truth comparison and ``report.json`` instead of ``metrics.json``
(``replaypage``).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from vecu.plant import scenarios
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.outdir import OutputDir
from vecu.tools.cli.progress import KERNELS_CODEC, KERNELS_OPEN_LOOP, Progress, compile_notice
from vecu.tools.report import replaypage
from vecu.tools.report.figures import Traces, make_figures
from vecu.tools.report.openloop import OpenLoop
from vecu.tools.report.page import observer_name, table_rows, write_html, write_markdown
from vecu.tools.report.replaydata import is_replay_folder, load_replay
from vecu.tools.report.replayfigs import make_figures as replay_figures
from vecu.tools.report.replayfigs import quality_shares
from vecu.tools.report.rundata import check_run_folder, stream_run
from vecu.tools.report.score import Scorer
from vecu.tools.rig.embedded import observer_params_for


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


def build_report(
    run: str | Path,
    out_dir: str | Path | None = None,
    params: str | None = None,
    progress: bool = False,
    option: str | None = "--out",
):
    """Draw and write the report of ``run`` into ``out_dir`` (default ``default_out``);
    ``progress``: show its four steps on stderr (``tools.cli.progress``)."""
    run = Path(run)
    out = Path(out_dir) if out_dir else default_out(run)
    with OutputDir(out, option if out_dir else None, [(run, "RUN")]) as od:
        replay = is_replay_folder(run)
        if run.is_dir() and not replay:
            check_run_folder(run)  # before any work: neither a run nor a replay folder
        if progress and not replay:  # a replay's report runs no compiled kernel
            compile_notice("vecu report", KERNELS_CODEC + KERNELS_OPEN_LOOP)
        bar = Progress("vecu report", 4, "steps", enabled=progress, every_s=5.0)
        with bar:
            if replay:
                return _build_replay(run, od, bar)
            return _build(run, od, params, bar)


def _build(run: Path, od: OutputDir, params: str | None, bar: Progress):
    """One pass over the run's blocks (``rundata.stream_run``): BO, both scores and the
    figures' curves taken block by block, nothing kept of a block after it."""
    out = od.path
    stream = stream_run(run)
    meta = stream.meta
    params = params or params_of(meta)
    model, traces = OpenLoop(params), Traces()
    uio, bo = Scorer(), Scorer()
    for block in stream:
        b = model.run(block)
        uio.add(block.truth, block.est, block.valid)
        bo.add(block.truth, b, block.valid)
        traces.add(block, b)
        bar.update_to(2.0 * stream.fraction())
    if not stream.rows:
        raise UserError(f"RUN: {run} holds no ECU cycles to report")
    bar.update_to(2)
    uio_m, bo_m = uio.result(), bo.result()
    what = (
        f"{meta['scenario']} on the {meta.get('model', '?')} plant, {meta.get('sensors', '?')} "
        f"sensors, seed {meta.get('seed', '?')}, {meta.get('mode', '?')} observer"
        if "scenario" in meta
        else run.name
    )
    title = f"vecu report: {what}"
    observer = observer_name(meta.get("mode"))
    staging = _staging(out)
    try:
        drawn = make_figures(traces, staging, what, observer)
        bar.update_to(3)
        figures = {stem: out / "figures" / p.name for stem, p in drawn.items()}
        meta_lines = _meta_lines(run, stream.rows, traces, params, observer)
        rows = table_rows(uio_m, bo_m)
        md, page = out / "report.md", out / "report.html"
        write_markdown(od.pending(md.name), title, meta_lines, rows, figures, observer)
        write_html(od.pending(page.name), title, meta_lines, rows, drawn, observer)
        od.write_json("metrics.json", {"uio": uio_m, "bo": bo_m})
        _swap_in(staging, out / "figures")
        od.commit()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    bar.update_to(4)
    return Report(out, figures, md, page, uio_m, bo_m)


def _build_replay(run: Path, od: OutputDir, bar: Progress) -> Report:
    """One pass over estimates.csv in blocks and one over ecu.log (``load_replay``): the
    figures' bounded curves and the quality's counts kept, nothing of a block after it."""
    out = od.path
    data = load_replay(run, lambda f: bar.update_to(2.0 * f))
    shares = quality_shares(data)
    what = f"replay of {Path(str(data.meta.get('log', run.name))).name}"
    title = f"vecu report: {what}"
    bar.update_to(2)
    staging = _staging(out)
    try:
        drawn = replay_figures(data, staging, what)
        bar.update_to(3)
        figures = {stem: out / "figures" / p.name for stem, p in drawn.items()}
        md, page = out / "report.md", out / "report.html"
        replaypage.write_markdown(od.pending(md.name), title, data, shares, figures)
        replaypage.write_html(od.pending(page.name), title, data, shares, drawn)
        metrics = data.meta.get("metrics") or None
        od.write_json("report.json", {"truth": False, "quality_share": shares, "metrics": metrics})
        _swap_in(staging, out / "figures")
        od.commit()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    bar.update_to(4)
    return Report(out, figures, md, page, metrics or {}, {})


def _staging(out: Path) -> Path:
    staging = Path(tempfile.mkdtemp(prefix=".figures.tmp-", dir=out))
    mask = os.umask(0)
    os.umask(mask)
    staging.chmod(0o777 & ~mask)  # mkdtemp makes it private; the figures are not
    return staging


def _meta_lines(run: Path, rows: int, traces: Traces, params: str, observer: str) -> list[str]:
    lines = [
        f"source: {run}",
        f"{rows} ECU cycles ({rows * 0.01:.2f} s), observer parameters {params}",
        f"reference = the plant's ground truth; {observer} = the ECU's estimates as sent on the "
        "bus; rows scored where the estimates were valid",
    ]
    if traces.env.width > 1:
        lines.append(
            f"figures: each stretch of {traces.env.width} cycles ({traces.env.width * 0.01:g} s) "
            "drawn as its minimum and maximum (the metrics use every cycle)"
        )
    return lines


def _swap_in(new: Path, target: Path) -> None:
    """Put the folder ``new`` in the place of ``target`` (two renames; the old one removed)."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(target, old)
    os.replace(new, target)
    if old is not None:
        with contextlib.suppress(OSError):
            shutil.rmtree(old)
