"""Exit-summary lines for fault runs: what was injected and how the ECU reacted (SPEC 6)."""

from __future__ import annotations


def reaction_lines(counters: dict, faults: dict | None = None) -> list[str]:
    """Lines for the ECU's fault reactions not in ``tools.cli.summary.counters_table``."""
    babbling = sum(v for k, v in counters.items() if k.startswith("babbling_") and k[9:].isupper())
    lines = [
        f"babbling inputs: {babbling} frames ignored in {counters.get('babbling_cycles', 0)} "
        f"cycles; stage overflows {counters.get('stage_overflow', 0)}; observer coasted on "
        f"held inputs {counters.get('coasted', 0)} cycles"
    ]
    if faults:
        inj = ", ".join(f"{k} {v}" for k, v in faults["injected"].items()) or "nothing"
        lines.append(
            f"faults injected (seed {faults['seed']}): {inj}; {faults['frames_in']} frames in, "
            f"{faults['frames_out']} out; at most {faults['max_tx_per_cycle']} frames sent "
            "per cycle"
        )
    return lines
