"""Did the log carry every input the observer needs, often enough, all along?

``judge(streams, ...)`` looks at what the replay saw of each input stream (``convert.Stream``:
frames, first and last time, longest silence) and returns a ``Coverage``:

- ``errors``: inputs never seen, or seen at less than half the rate the ECU's input timeout
  needs (``timeout_cycles`` x 10 ms between frames, so 33 Hz with the default 3 cycles), over
  the stretch where they were seen. The replay ends with exit 2 on them: its estimates would
  be invalid most of the time, silently. The sentence names the inputs, the rate seen and the
  message IDs the log does carry.
- ``warnings``: a rate below the needed one but not far below (expect timeouts), and a
  partial stretch: an input that starts late, stops early, or falls silent for longer than
  ``PARTIAL_S`` inside the log.
- ``doc``: per input stream, frames, rate, first/last time, longest gap, partial or not.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from vecu.ecu.runtime.clock import ECU_CYCLE_NS

PARTIAL_S = 1.0  # [s] missing at the start, the end or in one gap: a partial stretch
MIN_JUDGE_S = 1.0  # [s] a shorter log cannot tell a rate
IDS_LISTED = 12


@dataclass
class Coverage:
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    doc: dict = field(default_factory=dict)


def _ids(ids_seen: Counter) -> str:
    if not ids_seen:
        return "none"
    top = ids_seen.most_common(IDS_LISTED)
    text = ", ".join(f"0x{fid:X}{'x' if ext else ''} ({n})" for (fid, ext), n in top)
    more = len(ids_seen) - len(top)
    return text + (f" and {more} more" if more > 0 else "")


def judge(
    streams,
    inputs_of: dict[int, list[str]],
    log_s: float,
    timeout_cycles: float,
    ids_seen: Counter,
    other_channel: dict[str, int] | None = None,
) -> Coverage:
    """``inputs_of``: stream index -> observer inputs it carries (references excluded)."""
    cov = Coverage()
    need_hz = 1e9 / (timeout_cycles * ECU_CYCLE_NS)
    missing, slow = [], []
    other_channel = other_channel or {}
    for i, s in enumerate(streams):
        names = inputs_of.get(i, [])
        span = s.last_t - s.first_t if s.frames > 1 else 0.0
        rate = (s.frames - 1) / span if span > 0 else 0.0
        partial = (
            s.frames > 0
            and log_s >= MIN_JUDGE_S
            and (s.first_t > PARTIAL_S or log_s - s.last_t > PARTIAL_S or s.max_gap_s > PARTIAL_S)
        )
        cov.doc[s.label] = {
            "inputs": names,
            "frames": s.frames,
            "rate_hz": round(rate, 2),
            "first_s": round(s.first_t, 6) if s.frames else None,
            "last_s": round(s.last_t, 6) if s.frames else None,
            "longest_gap_s": round(s.max_gap_s, 4),
            "partial": bool(partial),
        }
        if not names:
            continue
        what = f"{', '.join(names)} ({s.label})"
        if s.frames == 0:
            extra = other_channel.get(s.message)
            missing.append(what + (f" [{extra} frames on other channels]" if extra else ""))
            continue
        if span >= MIN_JUDGE_S and rate < need_hz / 2:
            slow.append(f"{what} at {rate:.1f} Hz")
        elif span >= MIN_JUDGE_S and rate < need_hz:
            cov.warnings.append(
                f"input {what} arrives at {rate:.1f} Hz, below the {need_hz:.0f} Hz the input "
                f"timeout of {timeout_cycles:g} cycles needs: expect timeouts (raise "
                "timeout_cycles in the mapping)"
            )
        if partial:
            cov.warnings.append(
                f"input {what} covers only part of the log: seen from {s.first_t:.2f} s to "
                f"{s.last_t:.2f} s of {log_s:.2f} s, longest silence {s.max_gap_s:.2f} s; the "
                "estimates are invalid where it is missing"
            )
    if missing:
        cov.errors.append(
            f"input{'s' if len(missing) > 1 else ''} never seen in the log: "
            f"{'; '.join(missing)}; the log carries IDs {_ids(ids_seen)}"
        )
    if slow:
        cov.errors.append(
            f"input{'s' if len(slow) > 1 else ''} far below the {need_hz:.0f} Hz the ECU needs: "
            f"{'; '.join(slow)}; the estimates would be invalid most of the time (the log "
            f"carries IDs {_ids(ids_seen)})"
        )
    return cov
