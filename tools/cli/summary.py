"""The exit summary of a run: estimation errors against truth and the ECU's counters.

Plain text for the terminal, a dict for ``summary.json``. Formatting only; the
numbers come from ``tools.rig.metrics`` and ``ObserverEcu.counters``.
"""

from __future__ import annotations

import math

from vecu.tools.rig.metrics import GOALS, PAPER_FIGURES, WHEELS

LABELS = {
    "vx_max_abs_err": ("max |eVx|", "m/s"),
    "vy_max_abs_err": ("max |eVy|", "m/s"),
    "yaw_rate_max_abs_err": ("max |e yaw rate|", "rad/s"),
    "yaw_max_abs_err_deg": ("max |e yaw angle|", "deg"),
    "sideslip_max_abs_err_deg": ("max |e sideslip|", "deg"),
    "fx_rel_rms_err": ("Fx relative RMS error (pooled)", "-"),
    "fx_max_abs_err_N": ("max |eFx| (all wheels)", "N"),
    "fy_rel_rms_err": ("Fy relative RMS error (pooled)", "-"),
    "fy_max_abs_err_N": ("max |eFy| (all wheels)", "N"),
    "fz_max_abs_err_daN": ("max |eFz| (worst wheel)", "daN"),
    "torque_rms_err": ("torque RMS error (worst wheel)", "N m"),
}


def _num(v: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{v:.4g}"


def metrics_table(metrics: dict[str, float], mode: str = "") -> list[str]:
    """The headline metrics beside the paper's own figures (Callas) and the SPEC's goal.

    Fx and Fy are relative RMS errors pooled over the wheels where |F| > 300 N (SPEC 5); a run
    whose forces stay below that floor shows its max error in N instead.
    """
    who = f"{mode} mode" if mode else "measured"
    rows = [f"{'estimate':34s} {who:>10s} {'paper':>8s} {'goal':>8s}  unit"]
    for key, (label, unit) in LABELS.items():
        if key not in metrics:
            continue
        paper, goal = PAPER_FIGURES.get(key), GOALS.get(key)
        rows.append(
            f"{label:34s} {_num(metrics[key]):>10s} {_num(paper) if paper else '':>8s} "
            f"{_num(goal) if goal else '':>8s}  {unit}"
        )
    per_wheel = [
        f"  {w}: RMS {_num(metrics.get(f'torque_rms_err_{w}'))} max "
        f"{_num(metrics.get(f'torque_max_abs_err_{w}'))}"
        for w in WHEELS
        if f"torque_rms_err_{w}" in metrics
    ]
    if per_wheel:
        rows.append("torque error per wheel [N m]:" + ";".join(per_wheel))
    rows.append(
        "paper: the published figures of Ouahi & Saka (Callas, braking in turn); goal: SPEC 5 "
        "on scenarios no tuning has seen"
    )
    return rows


def quality_line(c: dict) -> str:
    """How much of the run the estimates were sent VALID, DEGRADED, INVALID (worst of a cycle)."""
    n = sum(c.get(f"quality_cycles_{q}", 0) for q in ("valid", "degraded", "invalid"))
    if not n:
        return "estimate quality: no cycle published"
    parts = [
        f"{q.upper()} {100.0 * c.get(f'quality_cycles_{q}', 0) / n:.1f} %"
        for q in ("valid", "degraded", "invalid")
    ]
    flags = []
    for w in WHEELS:
        if c.get(f"spikes_{w}", 0):
            flags.append(f"{c[f'spikes_{w}']} spike(s) on {w}")
        if c.get(f"inconsistent_cycles_{w}", 0):
            flags.append(f"{w} inconsistent {c[f'inconsistent_cycles_{w}'] / 100:.2f} s")
    for part in ("gyro", "ay", "ax"):
        if c.get(f"offset_cycles_{part}", 0):
            flags.append(f"{part} offset out of range {c[f'offset_cycles_{part}'] / 100:.2f} s")
    text = "estimate quality (worst estimate of each cycle): " + ", ".join(parts)
    return text + ("; sensors flagged: " + ", ".join(flags) if flags else "")


def counters_table(c: dict) -> list[str]:
    e2e = c.get("e2e", {})
    bad = {
        k: sum(v.get(i, 0) for v in e2e.values())
        for k, i in (
            ("crc", 10),
            ("repeated", 7),
            ("wrong_sequence", 8),
            ("some_lost", 9),
            ("bad_length", 11),
            ("out_of_range", 12),
        )
    }
    return [
        f"cycles {c['cycles']}, frames received {c['frames_rx']}, input frames taken "
        f"{c['frames_taken']}, frames sent {c['tx_frames']}",
        f"ignored: not an input {c['unknown_id']}"
        + (f" (CAN FD {c['fd_frames']}: the contract is classic CAN)" if c.get("fd_frames") else "")
        + f", own echo {c['own_echo']}; foreign "
        f"transmitter on our IDs {c['foreign_tx']}",
        "E2E rejections: " + ", ".join(f"{k} {v}" for k, v in bad.items()),
        f"timeouts {sum(c[k] for k in c if k.startswith('timeouts_'))}, plausibility failures "
        f"{sum(c[k] for k in c if k.startswith('plausibility_'))}, cycles with estimates "
        f"invalid {c['invalid_cycles']}",
        f"saturated signals {c['saturations']}, round-trip > LSB/2 {c['quant_violations']} "
        f"(worst {c['max_quant_err_ppm'] / 1e6:.3f} LSB), non-finite resets {c['nonfinite']}",
        f"send failures {c['tx_errors']}, receive failures {c['rx_errors']}, error frames "
        f"{c['error_frames']}, deadline misses {c['deadline_misses']}, clock jumps "
        f"{c['time_jumps']}",
    ]


def render(result, title: str) -> str:
    m = result.metrics
    lines = [title, "", *metrics_table(m, getattr(result, "mode_name", "")), ""]
    lines.append(
        f"simulated {result.sim_s:.2f} s in {result.wall_s:.2f} s wall "
        f"({result.sim_s / result.wall_s:.1f}x real time); ECU cycle median "
        f"{m.get('ecu_cycle_median_us', 0):.0f} us, p99 {m.get('ecu_cycle_p99_us', 0):.0f} us; "
        f"estimates valid {100 * m.get('valid_fraction', 0):.1f} % of cycles"
    )
    if result.realtime:
        rt = result.realtime
        lines.append(
            f"real time: {rt['deadline_misses']} deadline misses in {rt['cycles']} "
            f"ticks, jitter p99 {rt['jitter_p99_us']:.0f} us"
        )
    lines.append(quality_line(result.counters))
    lines += counters_table(result.counters)
    return "\n".join(lines)
