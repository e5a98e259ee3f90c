"""The vehicle bus contract: DBC files shipped as package data.

``dbc.path("vecu_inputs.dbc")`` returns the absolute path of a shipped file, so an
installed copy finds its DBC files from any working directory.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent

INPUTS = "vecu_inputs.dbc"
OUTPUTS = "vecu_outputs.dbc"
TRUTH = "vecu_truth.dbc"


def path(name: str) -> Path:
    """Absolute path of the shipped DBC file ``name`` (e.g. ``"vecu_inputs.dbc"``)."""
    p = _HERE / name
    if not p.is_file():
        shipped = ", ".join(sorted(f.name for f in _HERE.glob("*.dbc")))
        raise FileNotFoundError(f"no shipped DBC named {name!r}; shipped: {shipped}")
    return p


def all_paths() -> list[Path]:
    """Every DBC file shipped in this package, sorted by name."""
    return sorted(_HERE.glob("*.dbc"))
