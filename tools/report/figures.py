"""The paper's figures (Figs 6-14 style) as PNG: reference vs BO vs UIO, the error below.

One file per quantity (``FIGURES``): Vx, Vy, yaw angle, sideslip (one column), and Fx, Fy,
Fz, T at the front-left and rear-right wheels (two columns, as the paper shows them). The
top axes hold the reference (plant truth, black), the open-loop model BO (blue, dashed) and
the observer UIO (red, drawn underneath: with realistic sensors it is the noisiest);
the bottom axes their errors against the reference. Times are the
instants the values refer to: t_i + 10 ms for the row of cycle i (``rundata``). The yaw
angles start at 0 at the first valid row (as scored). T has no BO curve: BO is driven by the
true torques, so its T is the reference itself. Matplotlib's Agg backend: no display needed.

``Traces`` takes the run block by block (``add``) and keeps each drawn curve as an
``envelope.Envelope``: a run of up to 4096 cycles (41 s) is drawn sample by sample, a
longer one as the minimum and maximum of each of at most 4096 stretches of equal length
(the line covers every value, spikes included), so a report's memory does not grow with
the run's length.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from vecu.tools.report import envelope
from vecu.tools.report.envelope import Envelope
from vecu.tools.report.rundata import RunData
from vecu.tools.rig.embedded import ALIGN_CYCLES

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


# per figure key: the curves kept (reference, observer, BO, and the two errors)
CURVES = ("ref", "est", "model", "est_err", "model_err")


def _keys() -> list[str]:
    out = []
    for _name, key, _unit, _scale, per_wheel in FIGURES.values():
        out += [f"{key}_{w}" for w in SHOWN_WHEELS] if per_wheel else [key]
    return out


class Traces:
    """The drawn curves of a run given in blocks (module docstring)."""

    def __init__(self, bins: int | None = None) -> None:
        self.keys = _keys()
        self.env = Envelope(len(self.keys) * len(CURVES), bins or envelope.DEFAULT_BINS)
        self.yaw0: np.ndarray | None = None  # ref, est, model at the first valid row
        self.yaw_row0: np.ndarray | None = None  # the same at row 0 (no valid row at all)

    def add(self, data: RunData, bo: dict) -> None:
        m = data.t.size
        if m == 0:
            return
        rows = []
        for k in self.keys:
            ref, est, model = data.truth[k], data.est[k], bo[k]
            rows += [ref, est, model, est - ref, model - ref]
        yaw = np.array([data.truth["yaw"], data.est["yaw"], bo["yaw"]])
        if self.yaw_row0 is None:
            self.yaw_row0 = yaw[:, 0].copy()
        v = np.flatnonzero(data.valid == 1)
        if self.yaw0 is None and v.size:
            self.yaw0 = yaw[:, int(v[0])].copy()
        self.env.add(data.t + ALIGN_CYCLES * 0.01, np.array(rows))

    def curve(self, key: str, which: str, scale: float) -> tuple[np.ndarray, np.ndarray]:
        t, y = self.env.points(self.keys.index(key) * len(CURVES) + CURVES.index(which))
        if key == "yaw":  # open-loop integral: from 0 at the first valid row, as scored
            r, e, b = self.yaw0 if self.yaw0 is not None else self.yaw_row0
            y = y - {"ref": r, "est": e, "model": b, "est_err": e - r, "model_err": b - r}[which]
        return t, y * scale


def _panel(ax_top, ax_err, tr: Traces, key, scale, unit, with_bo=True, observer="UIO") -> None:
    ax_top.plot(*tr.curve(key, "ref", scale), **STYLE["ref"])
    if with_bo:
        ax_top.plot(*tr.curve(key, "model", scale), **STYLE["bo"])
    ax_top.plot(*tr.curve(key, "est", scale), **{**STYLE["uio"], "label": f"observer ({observer})"})
    ax_top.set_ylabel(unit)
    ax_top.grid(alpha=0.3)
    if with_bo:
        bo_err = {**STYLE["bo"], "label": "BO - reference"}
        ax_err.plot(*tr.curve(key, "model_err", scale), **bo_err)
    ax_err.plot(*tr.curve(key, "est_err", scale),
                **{**STYLE["uio"], "label": f"{observer} - reference"})  # fmt: skip
    ax_err.axhline(0.0, color="black", lw=0.6)
    ax_err.set_ylabel(f"error [{unit}]")
    ax_err.set_xlabel("time [s]")
    ax_err.grid(alpha=0.3)


def make_figures(
    traces: Traces, out_dir: Path, title: str = "", observer: str = "UIO"
) -> dict[str, Path]:
    """Write every figure of ``FIGURES`` into ``out_dir``; returns stem -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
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
            _panel(axes[0, j], axes[1, j], traces, k, scale, unit, with_bo, observer)
            if w:
                axes[0, j].set_title(f"{w} wheel")
        axes[0, 0].legend(loc="best", fontsize=8)
        axes[1, 0].legend(loc="best", fontsize=8)
        fig.suptitle(f"{name}\n{title}" if title else name, fontsize=10)
        fig.tight_layout()
        if traces.env.width > 1:
            fig.text(0.005, 0.005, f"each stretch of {traces.env.width} cycles drawn as its "
                     "minimum and maximum", fontsize=7, color="0.4")  # fmt: skip
        path = out_dir / f"{stem}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths[stem] = path
    return paths
