"""The sign and scale checks a vehicle engineer does by hand on a new car's log.

On the mapped inputs as 100 Hz series (``series.input_series``, observer units, ISO 8855),
while the car moves (median wheel speed, smoothed over 0.25 s, > 5 m/s):

- wheel speeds against each other: each wheel's median ratio to the median of the four
  (one wheel in km/h among m/s, or angular among linear, reads 3.6 or 1/R times the rest);
- yaw rate against the rear wheels: r = (v_RR - v_RL) / (2 E_R) (v = w R, E_R half track);
- lateral acceleration against yaw rate times speed: ay = r V (steady state);
- longitudinal acceleration against the derivative of the mean wheel speed: ax = dV/dt
  (a road grade adds an offset, not a sign);
- steering: the road-wheel angle swa / ratio against the kinematic one, L r / V (its sign;
  the scale only for gross errors: understeer and compliance make it 1..2);
- each speed reference (a ``[reference]`` in m/s) against the median wheel speed: its
  median ratio (a unit factor, 3.6 or 1.609, applied twice or not at all, is named).
ay and steering use the measured yaw rate when its check did not fail, else the wheels'.
Each relation is judged by ``evidence.relate`` (correlation, its significance and the
excitation over the noise, not a fixed amplitude): c <= -0.5 is an inverted sign; a slope
bracket far from 1 or near a known unit factor (9.81, 57.3) is a scale or unit mistake; no
correlation although the reference moved well means the signal does not follow at all.
What the log cannot tell is a finding with ``ok = None`` saying what to drive to tell it.
``Finding.fix`` says what to change on which line of the mapping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vecu.tools.mapping.entry import WHEEL_INPUTS, Source
from vecu.tools.mapping.evidence import C_SCALE, MIN_SAMPLES, Relation, relate, smooth
from vecu.tools.mapping.file import INPUTS, Mapping
from vecu.tools.mapping.series import Series
from vecu.tools.mapping.units import G0, speed_factor_name

V_MOVING = 5.0  # [m/s]
REF_TOL = 0.1  # a speed reference may read up to 10 % off the wheels (a speedometer's)
# (factor, what it means) for "input / expected" slopes far from 1
UNIT_HINTS = {
    "acc": ((1 / G0, 'it is in g: set unit = "g"'),
            (G0, 'it is in m/s^2, not g: set unit = "m/s^2"')),
    "rate": ((math.pi / 180, 'it is in rad/s, not deg/s: set unit = "rad/s"'),
             (180 / math.pi, 'it is in deg/s, not rad/s: set unit = "deg/s"')),
    "angle": ((math.pi / 180, 'it is in rad, not deg: set unit = "rad"'),
              (180 / math.pi, 'it is in deg, not rad: set unit = "deg"')),
}  # fmt: skip
# what each check needs from the drive: (what the log lacks, what to drive)
NEEDS = {
    "yaw_rate": ("turns", "a few turns above 5 m/s, a roundabout or a slalom"),
    "ay": ("turns", "steady turns above 8 m/s, a long bend or a roundabout"),
    "ax": ("speed changes", "firm accelerations and brakings above 5 m/s"),
    "swa": ("turns", "turns above 5 m/s with the steering well off centre"),
    "reference": ("driving", "a minute above 5 m/s"),
}


@dataclass
class Finding:
    input: str
    ok: bool | None  # None: the log cannot tell (not checked)
    text: str
    fix: str = ""  # what to change in the mapping ("" when ok)
    table: str = "inputs"  # where the input is in the mapping: inputs or reference
    lacks: str = ""  # when not checked: what the log lacks


def _unit_hint(kind: str, lo: float, hi: float) -> str:
    for factor, text in UNIT_HINTS.get(kind, ()):
        if lo / 1.5 < factor < hi * 1.5:
            return text
    return ""


def _unchecked(name: str, why: str, need: str, table: str = "inputs") -> Finding:
    lacks, drive = NEEDS[need]
    return Finding(name, None, f"{why}: drive {drive}", table=table, lacks=lacks)


def _judge(name: str, what: str, rel: Relation, unit: str, kind: str, lo: float,
           hi: float) -> tuple[Finding, float]:  # fmt: skip
    """One relation; returns the finding and the sign it implies (+1 / -1 / 0)."""
    if rel.n < MIN_SAMPLES:
        return _unchecked(name, f"the log has under 1 s of it above {V_MOVING:g} m/s", name), 0.0
    seen = (f"c = {rel.c:+.2f} over {rel.n_eff:.0f} independent samples; it moved "
            f"{rel.std_x:.2g} {unit} rms, {rel.snr:.1f} times its noise")  # fmt: skip
    if not rel.judged:
        if rel.refutes:
            return Finding(name, False, f"does not follow {what} ({seen}): is it the right "
                           "signal?", "check message and signal"), 0.0  # fmt: skip
        return _unchecked(name, f"too little evidence from {what} ({seen})", name), 0.0
    sign = 1.0 if rel.c > 0 else -1.0
    a_lo, a_hi = rel.bracket
    slope = f"{a_lo:.2f}" if a_hi < 1.05 * a_lo else f"{a_lo:.2f}..{a_hi:.2f}"
    notes, fixes = [], []
    if sign < 0:
        notes.append(f"is inverted against {what} ({seen})")
        fixes.append("flip sign")
    if a_hi < lo or a_lo > hi:
        hint = _unit_hint(kind, a_lo, a_hi)
        if hint:
            notes.append(f"is {slope} times {what}: {hint}")
            fixes.append(hint.split(": ", 1)[1])
        elif abs(rel.c) >= C_SCALE:
            notes.append(f"is {slope} times {what} (expected {lo:g}..{hi:g}): check unit and "
                         "scale")  # fmt: skip
            fixes.append("check unit and scale")
    if not notes:
        rough = "" if abs(rel.c) >= C_SCALE else ", its scale only checked for unit mistakes"
        return Finding(name, True, f"follows {what} (c = {rel.c:+.2f}, slope {slope}{rough})"), sign
    return Finding(name, False, "; ".join(notes), "; ".join(fixes)), sign


def _reference(name: str, src: Source, x: np.ndarray, vmed: np.ndarray,
               moving: np.ndarray) -> Finding:  # fmt: skip
    """A speed reference against the median wheel speed."""
    if not np.isfinite(x).any():
        return Finding(name, None, f"never seen in the log ({src.message}, 0x{src.frame_id:X})",
                       table="reference", lacks=f"{src.message} frames")  # fmt: skip
    m = moving & np.isfinite(x) & (np.abs(x) > 0.1 * V_MOVING)
    if int(m.sum()) < MIN_SAMPLES:
        return _unchecked(name, f"never read above {V_MOVING:g} m/s", "reference", "reference")
    q = x[m] / vmed[m]
    ratio = float(np.median(q))
    spread = float(np.median(np.abs(q / ratio - 1)))
    if spread > 0.2:
        return Finding(name, False, f"does not follow the wheel speeds (its ratio to them "
                       f"varies by {spread:.0%}): is it the right signal?",
                       "check message and signal", "reference")  # fmt: skip
    if abs(ratio - 1) <= REF_TOL:
        return Finding(name, True, f"reads {ratio:.3f} times the wheel speeds", table="reference")
    text = f"reads {ratio:.4g} times the wheel speeds"
    fixes = []
    if ratio < 0:
        fixes.append("flip sign")
    want = src.scale / abs(ratio)  # the scale that would make it read 1
    known = speed_factor_name(abs(ratio))
    if known:
        text += f" ({known})"
    if src.scale != 1 and abs(math.log(want)) < math.log(1 + REF_TOL):
        text += f"; its scale = {src.scale:g} is applied on top of its unit {src.unit or '?'}"
        fixes.append(f"remove scale = {src.scale:g} (the unit already converts to m/s)")
    elif abs(ratio) < 1 - REF_TOL or abs(ratio) > 1 + REF_TOL:
        fixes.append(f"set scale = {want:.6g}" + (f" or the right unit ({known})" if known else ""))
    return Finding(name, False, text, "; ".join(fixes), "reference")


def check(series: Series, mapping: Mapping) -> list[Finding]:
    """The findings, one per input and speed reference."""
    with np.errstate(invalid="ignore", divide="ignore"):  # standstill: 0/0 is masked out
        return _check(series, mapping)


def speed_references(mapping: Mapping) -> list[str]:
    return [n for n, s in mapping.reference.items() if s.si_unit == "m/s"]


def _check(series: Series, mapping: Mapping) -> list[Finding]:
    v, p = series.values, mapping.params
    radius = np.asarray(p.rolling_radius)
    lin = np.array([v[w] * radius[i] for i, w in enumerate(WHEEL_INPUTS)])  # [m/s]
    out: list[Finding] = []
    good = np.isfinite(lin).any(axis=0)
    vmed = np.full(lin.shape[1], np.nan)
    vmed[good] = np.nanmedian(lin[:, good], axis=0)
    vs = smooth(vmed)
    moving = np.nan_to_num(vs) > V_MOVING
    refs = speed_references(mapping)
    if int(moving.sum()) < MIN_SAMPLES:
        why = f"the log has under {MIN_SAMPLES / 100:g} s of driving above {V_MOVING:g} m/s"
        return [*(Finding(n, None, f"{why}: drive a minute above {V_MOVING:g} m/s",
                          lacks=f"driving above {V_MOVING:g} m/s") for n in INPUTS),
                *(Finding(n, None, f"{why}: drive a minute above {V_MOVING:g} m/s",
                          table="reference", lacks=f"driving above {V_MOVING:g} m/s")
                  for n in refs)]  # fmt: skip
    for i, w in enumerate(WHEEL_INPUTS):
        ratio = float(np.nanmedian((lin[i] / vmed)[moving]))
        if abs(ratio - 1) <= 0.03:
            out.append(Finding(w, True, f"reads {ratio:.3f} times the median wheel"))
            continue
        hint = ("" if not ratio > 0 else  # a wheel reading 0 or backwards: no unit mix-up
                "km/h against m/s" if abs(math.log(ratio / 3.6)) < 0.05 or
                abs(math.log(ratio * 3.6)) < 0.05 else
                "linear against angular speed" if abs(math.log(ratio / radius[i])) < 0.05 or
                abs(math.log(ratio * radius[i])) < 0.05 else "")  # fmt: skip
        out.append(Finding(w, False, f"reads {ratio:.3g} times the other wheels"
                           f"{f' ({hint})' if hint else ''}", "check unit and scale"))  # fmt: skip
    r_wheels = (lin[3] - lin[2]) / (2 * p.half_track_rear)
    r = v["yaw_rate"]
    f, _sign = _judge("yaw_rate", "the rear wheel-speed difference / track",
                      relate(r_wheels, r, moving), "rad/s", "rate", 0.7, 1.4)  # fmt: skip
    out.append(f)
    # the yaw-rate reference for ay and steering: the measured one unless it failed (cleaner),
    # else the wheels' (independent of the IMU's sign or unit)
    r_ref = r if f.ok is not False else r_wheels
    against = "yaw rate" if f.ok is not False else "wheels' yaw rate"
    after = ("" if f.ok is not None else
             " (the yaw rate itself is not checked: if ay and swa both read inverted, flip "
             "yaw_rate instead)")  # fmt: skip
    ay = v["ay"]
    fa = _judge("ay", f"{against} x speed", relate(r_ref * vmed, ay, moving), "m/s^2", "acc",
                0.6, 1.5)[0]  # fmt: skip
    dvdt = np.gradient(vmed, 0.01) if vmed.size > 1 else vmed
    out += [fa, _judge("ax", "dv/dt of the wheel speeds", relate(dvdt, v["ax"], moving),
                       "m/s^2", "acc", 0.6, 1.6)[0]]  # fmt: skip
    lin_range = moving & (np.abs(np.nan_to_num(smooth(ay))) < 4.0)
    fs = _judge("swa", f"{against} / speed (kinematic steering)",
                relate(p.wheelbase * r_ref / vmed, v["swa"] / p.steering_ratio, lin_range),
                "rad", "angle", 0.3, 6.0)[0]  # fmt: skip
    out.append(fs)
    for g in (fa, fs):
        if g.ok is False and after and "inverted" in g.text:
            g.text += after
    out += [_reference(n, mapping.reference[n], v[n], vmed, moving) for n in refs]
    return out
