"""Figures of a replay folder's report (PNG, matplotlib Agg): what the ECU estimated, from what.

One file per ``FIGURES`` entry that has data: the vehicle speeds and angles, the four wheels'
torques and forces, the mapping's references, the input frames fed to the ECU (only with
``vecu replay --with-inputs``) and the quality of each estimate over time (VALID green,
DEGRADED orange, INVALID red) beside its share of the cycles. No reference truth is drawn:
a replay folder has none. Times are the CSV's ``t`` (s after the log's first frame).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from tools.report.replaydata import ReplayData

DEG = 180.0 / math.pi
WHEELS = ("FL", "FR", "RL", "RR")
Q_COLORS = ("tab:green", "tab:orange", "tab:red")
Q_NAMES = ("VALID", "DEGRADED", "INVALID")
FIGURES = {
    "speeds": "Vehicle speeds",
    "angles": "Yaw and sideslip angles",
    "wheels": "Wheel torques and tire forces",
    "references": "Mapping references",
    "inputs": "Inputs fed to the ECU",
    "quality": "Quality of each estimate",
}


def quality_shares(data: ReplayData) -> dict[str, dict[str, float]]:
    """Per estimate, the share of cycles it was VALID, DEGRADED, INVALID."""
    out = {}
    for k, q in data.quality.items():
        n = max(q.size, 1)
        out[k] = {name.lower(): float(np.count_nonzero(q == c)) / n for c, name in
                  enumerate(Q_NAMES)}  # fmt: skip
    return out


def _unit(data: ReplayData, col: str, scale: float = 1.0) -> str:
    u = data.units.get(col, "")
    return "deg" + u[3:] if scale == DEG and u.startswith("rad") else u


def _rows(ax_list, data: ReplayData, keys, scale: float = 1.0) -> None:
    for ax, k in zip(ax_list, keys, strict=True):
        ax.plot(data.t, data.est[k] * scale, color="tab:red", lw=0.8, label=f"est_{k}")
        ax.set_ylabel(f"{k} [{_unit(data, f'est_{k}', scale)}]")
        ax.grid(alpha=0.3)


def _speeds(data: ReplayData, fig) -> None:
    axes = fig.subplots(3, 1, sharex=True)
    _rows(axes, data, ("vx", "vy", "yaw_rate"))
    for name, v in data.refs.items():  # a speed reference goes beside Vx
        if data.units.get(f"ref_{name}") == "m/s":
            axes[0].plot(data.t, v, color="black", lw=0.8, label=f"ref_{name} (mapping)")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")


def _angles(data: ReplayData, fig) -> None:
    axes = fig.subplots(2, 1, sharex=True)
    _rows(axes, data, ("yaw", "sideslip"), DEG)
    axes[-1].set_xlabel("time [s]")


def _wheels(data: ReplayData, fig) -> None:
    axes = fig.subplots(4, 1, sharex=True)
    for ax, q in zip(axes, ("torque", "fx", "fy", "fz"), strict=True):
        for w in WHEELS:
            ax.plot(data.t, data.est[f"{q}_{w}"], lw=0.8, label=w)
        ax.set_ylabel(f"{q} [{_unit(data, f'est_{q}_FL')}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time [s]")


def _references(data: ReplayData, fig) -> None:
    axes = np.atleast_1d(fig.subplots(len(data.refs), 1, sharex=True))
    for ax, (name, v) in zip(axes, data.refs.items(), strict=True):
        ax.plot(data.t, v, color="black", lw=0.8)
        ax.set_ylabel(f"{name} [{data.units.get(f'ref_{name}', '')}]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")


def _inputs(data: ReplayData, fig) -> None:
    groups = [("WS_FL", "WS_FR", "WS_RL", "WS_RR"), ("AX", "AY"), ("YAW_RATE",), ("SWA",)]
    groups = [[s for s in g if s in data.inputs] for g in groups]
    groups = [g for g in groups if g]
    axes = np.atleast_1d(fig.subplots(len(groups), 1, sharex=True))
    for ax, g in zip(axes, groups, strict=True):
        for s in g:
            t, v, _ = data.inputs[s]
            ax.plot(t, v, lw=0.8, label=s)
        ax.set_ylabel(f"[{data.inputs[g[0]][2]}]")
        ax.legend(loc="best", fontsize=8, ncol=4)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")


def _quality(data: ReplayData, fig) -> None:
    keys = list(data.quality)
    ax_time, ax_share = fig.subplots(1, 2, gridspec_kw={"width_ratios": [4, 1]}, sharey=True)
    codes = np.array([np.clip(data.quality[k], 0, 2) for k in keys])
    t = data.t
    extent = (float(t[0]), float(t[-1]) if t.size > 1 else float(t[0]) + 0.01, len(keys), 0)
    cmap = ListedColormap(Q_COLORS)
    ax_time.imshow(codes, aspect="auto", interpolation="nearest", cmap=cmap, vmin=0, vmax=2,
                   extent=extent)  # fmt: skip
    ax_time.set_yticks(np.arange(len(keys)) + 0.5, keys, fontsize=7)
    ax_time.set_xlabel("time [s]")
    shares = quality_shares(data)
    left = np.zeros(len(keys))
    for name, color in zip(Q_NAMES, Q_COLORS, strict=True):
        v = np.array([100.0 * shares[k][name.lower()] for k in keys])
        ax_share.barh(np.arange(len(keys)) + 0.5, v, left=left, color=color, label=name)
        left += v
    ax_share.set_xlim(0, 100)
    ax_share.set_xlabel("% of cycles")
    ax_share.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=7)


DRAW = {"speeds": _speeds, "angles": _angles, "wheels": _wheels,
        "references": _references, "inputs": _inputs, "quality": _quality}  # fmt: skip
SIZES = {"speeds": (9, 7), "angles": (9, 5), "wheels": (9, 9), "references": (9, 5),
         "inputs": (9, 8), "quality": (11, 7)}  # fmt: skip


def shown(data: ReplayData) -> list[str]:
    """The figures this folder has data for."""
    has = {"references": bool(data.refs), "inputs": bool(data.inputs),
           "quality": bool(data.quality)}  # fmt: skip
    return [s for s in FIGURES if has.get(s, True)]


def make_figures(data: ReplayData, out_dir: Path, title: str = "") -> dict[str, Path]:
    """Draw ``shown(data)`` into ``out_dir``; returns stem -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for stem in shown(data):
        fig = plt.figure(figsize=SIZES[stem])
        DRAW[stem](data, fig)
        fig.suptitle(f"{FIGURES[stem]}\n{title}" if title else FIGURES[stem], fontsize=10)
        fig.tight_layout()
        paths[stem] = out_dir / f"{stem}.png"
        fig.savefig(paths[stem], dpi=90)
        plt.close(fig)
    return paths
