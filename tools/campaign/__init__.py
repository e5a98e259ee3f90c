"""``vecu campaign``: sweeps and fleets of runs on Dask's distributed scheduler.

    spec.py     the campaign spec (TOML) and its runs (``Cell``, each with its ``run_id``)
    cell.py     one run on a worker: ``run_cell(cell) -> row``; ``rerun_line`` (vecu run ...)
    store.py    the results: one Parquet file, rewritten whole as runs finish (resumable)
    engine.py   the dask client (local cluster or ``--scheduler``) and the submission loop
    report.py   the HTML report: distributions per mode, scenario and vehicle, worst runs
    examples/   a spec to start from (``demo.toml``)

Needs the extra ``pip install "vecu[campaign]"`` (dask[distributed], pyarrow).
"""
