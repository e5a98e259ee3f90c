"""Figures of a replay folder's report (PNG, matplotlib Agg): what the ECU estimated, from what.

One file per ``FIGURES`` entry that has data: the vehicle speeds and angles, the four wheels'
torques and forces, the mapping's references, the input frames fed to the ECU (only with
``vecu replay --with-inputs``) and the quality of each estimate over time (VALID green,
DEGRADED orange, INVALID red) beside its share of the cycles. No reference truth is drawn:
a replay folder has none. Times are the CSV's ``t`` (s after the log's first frame).

The curves are ``replaydata``'s bounded ones: a replay of up to 4096 cycles (41 s) drawn
sample by sample, a longer one as the minimum and maximum of each of at most 4096 equal
stretches and its quality as each stretch's worst code (a note on the figure says so); the
quality image joins neighbouring columns by their worst code down to ``IMAGE_COLUMNS``, so
that drawing it on ~700 pixels drops no INVALID cycle.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from vecu.tools.report.replaydata import ReplayData

DEG = 180.0 / math.pi
WHEELS = ("FL", "FR", "RL", "RR")
Q_COLORS = ("tab:green", "tab:orange", "tab:red")
Q_NAMES = ("VALID", "DEGRADED", "INVALID")
IMAGE_COLUMNS = 500  # of the quality image at most (its axes are ~700 px wide at 90 dpi)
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
    n = max(data.rows, 1)
    for k, counts in data.counts.items():
        out[k] = {name.lower(): float(counts[c]) / n for c, name in enumerate(Q_NAMES)}
    return out


def _unit(data: ReplayData, col: str, scale: float = 1.0) -> str:
    u = data.units.get(col, "")
    return "deg" + u[3:] if scale == DEG and u.startswith("rad") else u


def _rows(ax_list, data: ReplayData, keys, scale: float = 1.0) -> None:
    for ax, k in zip(ax_list, keys, strict=True):
        t, y = data.curve(f"est_{k}")
        ax.plot(t, y * scale, color="tab:red", lw=0.8, label=f"est_{k}")
        ax.set_ylabel(f"{k} [{_unit(data, f'est_{k}', scale)}]")
        ax.grid(alpha=0.3)


def _speeds(data: ReplayData, fig) -> None:
    axes = fig.subplots(3, 1, sharex=True)
    _rows(axes, data, ("vx", "vy", "yaw_rate"))
    for name in data.refs:  # a speed reference goes beside Vx
        if data.units.get(f"ref_{name}") == "m/s":
            axes[0].plot(*data.curve(f"ref_{name}"), color="black", lw=0.8,
                         label=f"ref_{name} (mapping)")  # fmt: skip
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
            ax.plot(*data.curve(f"est_{q}_{w}"), lw=0.8, label=w)
        ax.set_ylabel(f"{q} [{_unit(data, f'est_{q}_FL')}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time [s]")


def _references(data: ReplayData, fig) -> None:
    axes = np.atleast_1d(fig.subplots(len(data.refs), 1, sharex=True))
    for ax, name in zip(axes, data.refs, strict=True):
        ax.plot(*data.curve(f"ref_{name}"), color="black", lw=0.8)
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
            ax.plot(*data.inputs[s].points(), lw=0.8, label=s)
        ax.set_ylabel(f"[{data.inputs[g[0]].unit}]")
        ax.legend(loc="best", fontsize=8, ncol=4)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")


def _group(columns: int) -> int:
    """Columns of the quality image joined into one so that at most ``IMAGE_COLUMNS`` remain."""
    return max(-(-columns // IMAGE_COLUMNS), 1)


def _quality(data: ReplayData, fig) -> None:
    keys = data.quality
    ax_time, ax_share = fig.subplots(1, 2, gridspec_kw={"width_ratios": [4, 1]}, sharey=True)
    codes = data.worst(keys)  # one column per cycle, or the worst code of each stretch
    k = _group(codes.shape[1])
    if k > 1:  # the worst of k neighbours: nearest-neighbour drawing would drop columns
        codes = np.pad(codes, ((0, 0), (0, -codes.shape[1] % k)))
        codes = codes.reshape(len(keys), -1, k).max(axis=2)
    t0, t1 = data.t_span
    extent = (t0, t1 if data.rows > 1 else t0 + 0.01, len(keys), 0)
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


def binned_note(data: ReplayData, stem: str) -> str | None:
    """What figure ``stem`` of a long replay draws, or None when it draws every sample."""
    if stem == "inputs":
        w = max(c.env.width for c in data.inputs.values())
        what = f"each stretch of {w} frames of a message"
    else:
        w = data.curves.width
        if stem == "quality":
            w *= _group(data.worst(data.quality[:1]).shape[1])
        what = f"each stretch of {w} cycles ({w * 0.01:g} s)"
    if w == 1:
        return None
    tail = ", the quality as its worst code" if stem == "quality" else ""
    return f"{what} drawn as its minimum and maximum{tail}"


def make_figures(data: ReplayData, out_dir: Path, title: str = "") -> dict[str, Path]:
    """Draw ``shown(data)`` into ``out_dir``; returns stem -> path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for stem in shown(data):
        fig = plt.figure(figsize=SIZES[stem])
        DRAW[stem](data, fig)
        fig.suptitle(f"{FIGURES[stem]}\n{title}" if title else FIGURES[stem], fontsize=10)
        fig.tight_layout()
        note = binned_note(data, stem)
        if note:
            fig.text(0.005, 0.005, note, fontsize=7, color="0.4")
        paths[stem] = out_dir / f"{stem}.png"
        fig.savefig(paths[stem], dpi=90)
        plt.close(fig)
    return paths
