"""Running a campaign's cells on Dask's distributed scheduler, results kept as they finish.

``open_client(scheduler, workers)``: with ``scheduler`` (``tcp://HOST:8786``) a client of that
cluster (its workers need this same vecu installed); without, an embedded ``LocalCluster`` of
``workers`` worker processes (default: one per core), one thread each (the runs are
CPU-bound Python: processes, not threads). ``execute(client, cells, store, ...)`` submits every
cell not already in the store as one task (key ``vecu-<run_id>``: the scheduler never runs a
key twice at once), keeps each row as its task finishes and flushes the store at the end.
It looks at ``should_stop`` every ``POLL_S`` (a signal: the runs not finished are cancelled,
the finished ones kept; a resumed campaign runs the rest).

Failures: a worker that dies takes its running tasks with it; the scheduler runs them again
elsewhere (its nanny restarts the worker) and the row arrives once. A task that fails for
another reason (a bug, or the same worker death more than the scheduler allows) leaves no
row: it is counted in ``Outcome.failed`` and runs again when the campaign is resumed.

Kernels: ``warm_workers(client, parts)``, before ``execute``, has every worker connected
then run ``tools.cli.commands.warmup.warm(parts)`` once, as a task pinned to it (a task, not
``client.run``: a compile of minutes would block the worker's event loop and its
heartbeats): each compiles the numba kernels or loads them from the cache before the
campaign's clock (``Outcome.wall_s``) starts, so that clock counts runs only; ``Warm``
says how long that took and how many workers compiled. A worker that joins later (or the
nanny's restart of one that died) compiles or loads on its first run.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from vecu.tools.campaign.cell import run_cell
from vecu.tools.campaign.spec import Cell
from vecu.tools.campaign.store import ResultStore

log = logging.getLogger(__name__)
POLL_S = 0.1  # [s] how often the loop looks at finished runs and at a stop request
KILL_S = 0.5  # [s] a stopped campaign's workers get this long to end their run
ALIVE_S = 2.0  # [s] how often the warm-up looks for workers that left


@dataclass
class Outcome:
    total: int  # runs in the spec
    skipped: int  # already in the results
    ran: int = 0  # rows added now
    errors: int = 0  # rows whose run could not be done (their ``error`` column)
    failed: list[str] = field(default_factory=list)  # tasks lost: no row, rerun on resume
    stopped: bool = False
    wall_s: float = 0.0


@dataclass
class Warm:
    workers: int = 0  # workers that warmed (connected at the start, still there at the end)
    compiled: int = 0  # of them, those that compiled kernels (the others loaded the cache)
    seconds: float = 0.0  # [s] wall time until every worker had its kernels
    stopped: bool = False


def _warm_worker(parts: tuple[str, ...]) -> int:
    """On a worker: load or compile the kernels of ``parts``; the kernels compiled."""
    from vecu.tools.cli.commands.warmup import warm

    return sum(r.compiled for r in warm(parts))


def _worker_cold(parts: tuple[str, ...]) -> bool:
    """On a worker: whether some of ``parts`` has no cached kernels there."""
    from vecu.tools.cli.commands.warmup import parts_cold

    return parts_cold(parts)


def workers_cold(client, parts: Iterable[str]) -> int:
    """How many of the connected workers have some of ``parts`` not cached (a look at
    each one's cache folder: milliseconds, once numba is imported there)."""
    got = client.run(_worker_cold, tuple(parts), on_error="return")
    return sum(v is not False for v in got.values())  # an error: assume it compiles


def warm_workers(
    client, parts: Iterable[str], should_stop: Callable[[], bool] | None = None
) -> Warm:
    """Every worker connected now loads (or compiles) the kernels of ``parts``, one pinned
    task each; returns when all have, or when ``should_stop`` says so (the tasks cancelled)."""
    parts = tuple(parts)
    stop = should_stop or (lambda: False)
    t0 = time.monotonic()
    pending = {}
    for addr in client.scheduler_info()["workers"]:
        fut = client.submit(_warm_worker, parts, workers=[addr], allow_other_workers=False,
                            pure=False)  # fmt: skip
        pending[fut] = addr
    out = Warm()
    next_look = t0 + ALIVE_S
    try:
        while pending:
            if stop():
                out.stopped = True
                break
            for fut in [f for f in pending if f.done()]:
                addr = pending.pop(fut)
                try:
                    compiled = fut.result()
                except Exception as exc:  # that worker compiles on its first run instead
                    log.warning("warming worker %s failed: %s: %s", addr,
                                type(exc).__name__, exc)  # fmt: skip
                    continue
                out.workers += 1
                out.compiled += compiled > 0
            if pending and time.monotonic() >= next_look:
                next_look += ALIVE_S
                alive = set(client.scheduler_info()["workers"])
                for fut in [f for f, a in pending.items() if a not in alive]:
                    del pending[fut]  # gone: a task pinned to it would wait for ever
                    fut.cancel()
            if pending:
                time.sleep(POLL_S)
    finally:
        if pending:
            client.cancel(list(pending))
        out.seconds = time.monotonic() - t0
    return out


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask client: of the cluster at ``scheduler``, or of a new local cluster."""
    from dask.distributed import Client, LocalCluster

    # distributed logs every connection at INFO and a closing cluster's comms at ERROR: the
    # campaign reports its own outcome (lost runs included), so only the critical is shown
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    if scheduler:
        return Client(scheduler, timeout="10s")
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: two campaigns (or tests) never collide
        silence_logs=logging.CRITICAL,  # a stopped campaign's killed workers log their lost comms
    )
    return Client(cluster)


def close_client(client, fast: bool = False) -> None:
    """Close the client and its local cluster; ``fast`` (after a stop request): the workers
    still running a cell are killed after ``KILL_S`` instead of the nanny's 4 s of grace."""
    cluster = client.cluster
    if fast and cluster is not None and getattr(cluster, "workers", None):
        with contextlib.suppress(Exception):  # closing anyway: whatever is left, below
            cluster.sync(_close_workers, cluster, KILL_S)
    client.close()
    if cluster is not None:
        cluster.close()


async def _close_workers(cluster, timeout: float) -> None:
    await asyncio.gather(*(w.close(timeout=timeout) for w in list(cluster.workers.values())))


def _eta(done: int, total: int, elapsed: float) -> str:
    if not done:
        return "rate -"
    rate = done / elapsed
    left = (total - done) / rate
    return f"{rate:.2f} runs/s, ETA {left:.0f} s"


def _take(fut, by_key: dict[str, Cell], store: ResultStore, out: Outcome) -> None:
    """Keep a finished task's row (a failed task: counted, no row, resume reruns it)."""
    try:
        row = fut.result()
    except Exception as exc:  # the task is lost, not the campaign: resume reruns it
        out.failed.append(by_key[fut.key].run_id)
        log.warning("run %s failed: %s: %s", fut.key, type(exc).__name__, exc)
        return
    finally:
        fut.release()
    if store.add(row):
        out.ran += 1
        out.errors += bool(row.get("error"))


def execute(
    client,
    cells: Iterable[Cell],
    store: ResultStore,
    progress: Callable[[int, int, str], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> Outcome:
    """Run every cell without a row in ``store``; rows are added as they finish."""
    from dask.distributed import as_completed

    cells = list(cells)
    done = store.done
    todo = [c for c in cells if c.run_id not in done]
    out = Outcome(total=len(cells), skipped=len(cells) - len(todo))
    t0 = time.monotonic()
    if not todo:
        store.flush()
        return out
    keys = [f"vecu-{c.run_id}" for c in todo]
    futures = client.map(run_cell, todo, key=keys, pure=False)
    by_key = dict(zip(keys, todo, strict=True))
    if progress is not None:
        progress(0, len(todo), _eta(0, len(todo), 0.0))
    stop = should_stop or (lambda: False)
    try:
        ready = as_completed(futures)
        while not ready.is_empty():
            if stop():
                out.stopped = True
                break
            batch = ready.next_batch(block=False)
            if not batch:
                time.sleep(POLL_S)  # a signal is seen within POLL_S, whatever the runs take
                continue
            for fut in batch:
                _take(fut, by_key, store, out)
            if progress is not None:
                n = out.ran + len(out.failed)
                progress(n, len(todo), _eta(n, len(todo), time.monotonic() - t0))
    finally:
        if out.stopped:
            client.cancel(futures)
        store.flush()
        out.wall_s = time.monotonic() - t0
    return out
