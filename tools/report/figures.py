"""The paper's figures (Figs 6-14 style) as PNG: reference vs BO vs UIO, the error below.

One file per quantity (``FIGURES``): Vx, Vy, yaw angle, sideslip (one column), and Fx, Fy,
Fz, T at the front-left and rear-right wheels (two columns, as the paper shows them). The
top axes hold the reference (plant truth, black), the open-loop model BO (blue, dashed) and
the observer UIO (red, drawn underneath: with realistic sensors it is the noisiest);
the bottom axes their errors against the reference. Times are the
instants the values refer to: t_i + 10 ms for the row of cycle i (``rundata``). The yaw
angles start at 0 at the first valid row (as scored). T has no BO curve: BO is driven by the
true torques, so its T is the reference itself. Matplotlib's Agg backend: no display needed.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tools.embedded import ALIGN_CYCLES
from tools.report.rundata import RunData

DEG = 180.0 / math.pi
# file stem -> (title, key or per-wheel prefix, unit, scale, per wheel)
FIGURES: dict[str, tuple[str, str, str, float, bool]] = {
    "vx": ("Longitudinal speed Vx", "vx", "m/s", 1.0, False),
    "vy": ("Lateral speed Vy", "vy", "m/s", 1.0, False),
    "yaw": ("Yaw angle", "yaw", "deg", DEG, False),
    "sideslip": ("Sideslip angle", "sideslip", "deg", DEG, False),
    "fx": ("Longitudinal tire force Fx", "fx", "N", 1.0, True),
    "fy": ("Lateral tire force Fy", "fy", "N", 1.0, True),
    "fz": ("Vertical tire load Fz", "fz", "N", 1.0, True),
    "torque": ("Wheel torque T", "torque", "N m", 1.0, True),
}
SHOWN_WHEELS = ("FL", "RR")
STYLE = {
    # drawn UIO first (it is the noisiest), reference and BO on top so they stay visible
    "ref": {"color": "black", "lw": 1.4, "label": "reference (plant)", "zorder": 3},
    "bo": {
        "color": "tab:blue",
        "lw": 1.2,
        "ls": "--",
        "label": "open-loop model (BO)",
        "zorder": 4,
    },
    "uio": {"color": "tab:red", "lw": 0.9, "alpha": 0.85, "label": "observer (UIO)", "zorder": 2},
}


def _series(data: RunData, bo: dict, key: str, scale: float):
    ref, est, model = data.truth[key], data.est[key], bo[key]
    if key == "yaw":  # open-loop integral: from 0 at the first valid row, as scored
        v = np.flatnonzero(data.valid == 1)
        i0 = int(v[0]) if v.size else 0
        ref, est, model = ref - ref[i0], est - est[i0], model - model[i0]
    return ref * scale, est * scale, model * scale


def _panel(ax_top, ax_err, t, ref, est, model, unit, with_bo=True, observer="UIO") -> None:
    ax_top.plot(t, ref, **STYLE["ref"])
    if with_bo:
        ax_top.plot(t, model, **STYLE["bo"])
    ax_top.plot(t, est, **{**STYLE["uio"], "label": f"observer ({observer})"})
    ax_top.set_ylabel(unit)
    ax_top.grid(alpha=0.3)
    if with_bo:
        ax_err.plot(t, model - ref, **{**STYLE["bo"], "label": "BO - reference"})
    ax_err.plot(t, est - ref, **{**STYLE["uio"], "label": f"{observer} - reference"})
    ax_err.axhline(0.0, color="black", lw=0.6)
    ax_err.set_ylabel(f"error [{unit}]")
    ax_err.set_xlabel("time [s]")
    ax_err.grid(alpha=0.3)


def make_figures(
    data: RunData, bo: dict, out_dir: Path, title: str = "", observer: str = "UIO"
) -> dict[str, Path]:
    """Write every figure of ``FIGURES`` into ``out_dir``; returns stem -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    t = data.t + ALIGN_CYCLES * 0.01
    paths = {}
    for stem, (name, key, unit, scale, per_wheel) in FIGURES.items():
        with_bo = stem != "torque"
        cols = SHOWN_WHEELS if per_wheel else (None,)
        fig, axes = plt.subplots(
            2,
            len(cols),
            figsize=(5.2 * len(cols) + 1.5 if per_wheel else 8.0, 5.6),
            sharex=True,
            squeeze=False,
            gridspec_kw={"height_ratios": [2, 1]},
        )
        for j, w in enumerate(cols):
            k = f"{key}_{w}" if w else key
            ref, est, model = _series(data, bo, k, scale)
            _panel(axes[0, j], axes[1, j], t, ref, est, model, unit, with_bo, observer)
            if w:
                axes[0, j].set_title(f"{w} wheel")
        axes[0, 0].legend(loc="best", fontsize=8)
        axes[1, 0].legend(loc="best", fontsize=8)
        fig.suptitle(f"{name}\n{title}" if title else name, fontsize=10)
        fig.tight_layout()
        path = out_dir / f"{stem}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths[stem] = path
    return paths
