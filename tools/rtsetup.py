"""Process set-up for real-time loops, done once at start (openpilot's way).

``prepare_realtime(priority, cpu)``: moves everything allocated so far out of the
garbage collector's generations (``gc.freeze``) so a collection cannot stall a cycle,
optionally pins the process to one CPU and asks for SCHED_FIFO at ``priority``.
Each step that the OS refuses is reported, not raised: the loop still runs, with
more jitter.
"""

from __future__ import annotations

import gc
import logging
import os

log = logging.getLogger(__name__)


def prepare_realtime(priority: int | None = None, cpu: int | None = None) -> dict[str, str]:
    done: dict[str, str] = {}
    gc.collect()
    gc.freeze()
    done["gc"] = "frozen"
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
            done["affinity"] = f"cpu {cpu}"
        except (OSError, AttributeError) as exc:
            done["affinity"] = f"refused ({exc})"
    if priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            done["scheduler"] = f"SCHED_FIFO {priority}"
        except (OSError, AttributeError) as exc:
            done["scheduler"] = f"refused ({exc})"
    for k, v in done.items():
        log.info("real-time set-up: %s %s", k, v)
    return done
