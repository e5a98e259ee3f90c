"""The exit status of a scored run (``vecu run``, and any command that scores estimates).

``run_verdict(metrics, counters, faults)`` returns ``(status, reason)``:
    0, None      some estimates were valid and every figure is a finite number
    1, sentence  no estimate was valid in any cycle (with the likeliest cause, read from the
                 ECU's counters and the injected faults), or a figure could not be computed
                 (a relative error without a truth peak, e.g. a run too short to reach the
                 manoeuvre: it is null in the JSON)
``EXIT_NO_RESULT`` is that status; the README states it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

EXIT_NO_RESULT = 1


def _sum(counters: Mapping[str, Any], prefix: str) -> int:
    return sum(int(v) for k, v in counters.items() if k.startswith(prefix) and k[len(prefix) :])


def _e2e_rejections(counters: Mapping[str, Any]) -> int:
    # verdict slots of each input's receiver state (ecu.com.e2e): REPEATED .. OUT_OF_RANGE
    e2e = counters.get("e2e", {})
    return sum(int(v.get(i, 0)) for v in e2e.values() for i in (7, 8, 10, 11, 12))


def why_no_valid(counters: Mapping[str, Any], faults: Mapping[str, Any] | None = None) -> str:
    """The likeliest reason why no estimate was ever valid, from the ECU's counters."""
    rx = int(counters.get("frames_rx", 0))
    taken = int(counters.get("frames_taken", 0))
    injected = (faults or {}).get("injected", {}) or {}
    dropped = int(injected.get("drop", 0))
    if rx == 0:
        extra = f" (the fault injection dropped {dropped} frames)" if dropped else ""
        return f"no frame reached the ECU{extra}"
    if taken == 0:
        fd = int(counters.get("fd_frames", 0))
        fd_text = f", {fd} of them CAN FD (the contract is classic CAN)" if fd else ""
        return (
            f"none of the {rx} frames received was a usable input frame: "
            f"{counters.get('unknown_id', 0)} were not inputs{fd_text}, "
            f"{_e2e_rejections(counters)} failed the E2E check"
        )
    return (
        f"the inputs never became valid together: {taken} input frames taken, timeouts "
        f"{_sum(counters, 'timeouts_')}, plausibility failures {_sum(counters, 'plausibility_')}, "
        f"E2E rejections {_e2e_rejections(counters)}"
    )


def run_verdict(
    metrics: Mapping[str, Any],
    counters: Mapping[str, Any],
    faults: Mapping[str, Any] | None = None,
) -> tuple[int, str | None]:
    """(exit status, one-sentence reason or None) of a scored run."""
    cycles = int(counters.get("cycles", 0))
    if float(metrics.get("valid_fraction", 0.0) or 0.0) <= 0.0:
        return EXIT_NO_RESULT, (
            f"no estimate was valid in {cycles} cycles: {why_no_valid(counters, faults)}; "
            f"exit status {EXIT_NO_RESULT}"
        )
    bad = sorted(
        k for k, v in metrics.items() if isinstance(v, float | int) and not math.isfinite(v)
    )
    if bad:
        shown = ", ".join(bad[:4]) + (f" and {len(bad) - 4} more" if len(bad) > 4 else "")
        return EXIT_NO_RESULT, (
            f"{shown} cannot be computed on this run (no truth peak to relate the error to, "
            "e.g. a run too short to reach the manoeuvre) and are null in summary.json; "
            f"exit status {EXIT_NO_RESULT}"
        )
    return 0, None
