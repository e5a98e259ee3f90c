"""What ``vecu identify`` prints and the JSON it writes beside the parameter file.

``fit_table`` is the table of every model part's error on the training and the test set
(``evaluate.KEYS``); ``summary_lines`` the fitted values and what they imply, with warnings;
``to_json`` everything (fits, scores per set and per run, the written section) as plain data.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.tools.identify.pipeline import Identification
from vecu.tools.identify.radius import WARN_SHARE

# (model part, label, score key, scale, format)
ROWS = (
    ("suspension", "roll RMS [mrad]", "roll_rms", 1e3, "{:.2f}"),
    ("suspension", "pitch RMS [mrad]", "pitch_rms", 1e3, "{:.2f}"),
    ("loads", "Fz RMS [N]", "fz_rms", 1.0, "{:.1f}"),
    ("loads", "Fz max |e| [N]", "fz_max", 1.0, "{:.0f}"),
    ("tire", "Fx RMS [N]", "fx_rms", 1.0, "{:.1f}"),
    ("tire", "Fx rel. RMS [-]", "fx_rel", 1.0, "{:.3f}"),
    ("tire", "Fy RMS [N]", "fy_rms", 1.0, "{:.1f}"),
    ("tire", "Fy rel. RMS [-]", "fy_rel", 1.0, "{:.3f}"),
)
MASS_WARN = 0.03  # [-] implied mass off the base's by more than this: warn


def _cell(v: float, scale: float, fmt: str) -> str:
    return "n/a" if v is None or not math.isfinite(v) else fmt.format(v * scale)


def fit_table(ident: Identification) -> list[str]:
    """The train / test table, one line per model part and quantity."""
    tr, te = ident.scores["train"], ident.scores["test"]
    test_head = "test" if ident.test_names else "test (none)"
    lines = [f"{'model part':<12} {'error':<18} {'training':>10} {test_head:>12}"]
    for part, label, key, scale, fmt in ROWS:
        lines.append(
            f"{part:<12} {label:<18} {_cell(tr[key], scale, fmt):>10} "
            f"{_cell(te[key], scale, fmt):>12}"
        )
    return lines


def summary_lines(ident: Identification, base: VehicleParams) -> list[str]:
    """Fitted values, implied geometry and warnings (one line each)."""
    s, st, sp, sens, rad = ident.suspension, ident.static, ident.split, ident.sensors, ident.radius
    age = "n/a" if sens.abs_age is None else f"{sens.abs_age * 1e3:.1f} ms"
    grav = "n/a" if sens.gravity_gain is None else f"{sens.gravity_gain:.3f}"
    out = [
        f"brake balance front {sp.brake.share:.3f}, drive share front {sp.drive.share:.3f}, "
        f"ABS age {age}, IMU gravity gain {grav} (imu_gravity = {sens.imu_gravity})",
        f"roll filter {s.roll.frequency:.2f} rad/s, damping {s.roll.damping:.3f}, gradient "
        f"{s.roll.gradient:.5f} rad per m/s^2; pitch {s.pitch.frequency:.2f} rad/s, damping "
        f"{s.pitch.damping:.3f}, gradient {s.pitch.gradient:.5f}; heave {ident.loads.heave[0]:.1f} "
        f"rad/s, damping {ident.loads.heave[1]:.2f}",
        f"static axle loads: front {st.front_axle:.0f} N, rear {st.rear_axle:.0f} N -> mass "
        f"{st.mass:.1f} kg (base {base.mass:.1f}), lf {st.lf:.3f} m (base {base.lf:.3f})",
        f"implied by the load transfer: CG height {st.cg_height:.3f} m (base "
        f"{base.cg_height:.3f}), lateral transfer height {st.load_height:.3f} m, front "
        f"roll-stiffness share {st.roll_share_front:.3f}",
        "rolling radius (free rolling) "
        + " ".join("n/a" if r != r else f"{r:.4f}" for r in rad.radius)
        + " m (base "
        + " ".join(f"{r:.4f}" for r in rad.base)
        + ")",
    ]
    if st.quiet_loads is not None:
        d = max(abs(a - b) for a, b in zip(st.quiet_loads, st.wheel_loads, strict=True))
        out.append(f"static loads vs the quiet stretches ({st.quiet_rows} rows): within {d:.0f} N")
    if ident.tire.at_bound:
        out.append("tire coefficients on a bound of the fit: " + ", ".join(ident.tire.at_bound))
    warn = []
    if abs(st.mass / base.mass - 1.0) > MASS_WARN:
        warn.append(f"the implied mass {st.mass:.0f} kg differs from the base's {base.mass:.0f}")
    if rad.worst_share == rad.worst_share and rad.worst_share > WARN_SHARE:
        warn.append("the rolling radius differs from the base's by more than 0.5 %")
    for name, f in (("roll", s.roll), ("pitch", s.pitch)):
        if f.at_edge:
            warn.append(f"the {name} filter's optimum is on the border of the grid")
    if ident.loads.heave_at_edge:
        warn.append("the heave filter's optimum is on the border of the grid")
    if not ident.tire.success:
        warn.append("the tire fit stopped before converging (max evaluations)")
    out += [f"warning: {w}" for w in warn]
    return out


def _plain(v: Any) -> Any:
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return _plain(v.item())
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def to_json(ident: Identification, meta: dict[str, Any], section: dict) -> dict[str, Any]:
    """Everything as JSON-ready data (NaN as null)."""
    return _plain(
        {
            **meta,
            "training": ident.train_names,
            "test": ident.test_names,
            "scores": ident.scores,
            "scores_per_run": ident.runs,
            "fits": {
                "suspension": ident.suspension,
                "loads": {
                    "coef": ident.loads.coef,
                    "rms": ident.loads.rms,
                    "rows": ident.loads.rows,
                    "heave": ident.loads.heave,
                    "heave_at_edge": ident.loads.heave_at_edge,
                },
                "static": ident.static,
                "tire": ident.tire,
                "split": ident.split,
                "radius": ident.radius,
                "sensors": ident.sensors,
            },
            "estimator": section,
        }
    )
