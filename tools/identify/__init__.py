"""Calibration: the ekf mode's ``[estimator]`` section from runs with truth (``vecu identify``),
and the paper modes' Burckhardt tire curve (``vecu tirefit``).

Data (one table per run, ``table.RunTable``: the measured inputs the ECU decodes and the
plant's truth, one row per 10 ms cycle) comes from simulated scenarios (``simulate``) or from
candump logs with truth frames (``logsource``); the training and test sets are declared in
``sets`` (the accuracy bench reads them too). The fits, one module each, each stating its
model and method in its docstring:

    suspension   roll and pitch filters (frequency, damping, gradient)
    loads        the load model's 11 coefficients per wheel (c0: the static loads) and the
                 heave filter's frequency and damping
    static       static axle loads, and the mass, CG position, CG height and roll-stiffness
                 share the load model implies (reported, for the user's checks)
    tire_ekf     the 17 keys of [estimator.tire] (bounded least squares)
    split        brake balance and drive split (truth torques)
    radius       rolling radius (free-rolling stretches; a check of the base file)
    sensors      the ABS age and whether the IMU reads the gravity of roll and pitch
    filters      the ECU's suspension filter as a linear filter over a run (used by the fits)

``pipeline`` runs them in order and scores every model part on the training and the test set
(``evaluate``); ``section`` maps the results to the TOML keys (``tomlout`` formats them),
``write`` checks and writes the file, ``report`` prints the tables and builds the JSON.
``drive/`` calibrates a car from a drive log and its data sheet.

The two tire fits sit side by side and fit different models: ``tire_ekf`` the ekf's
Magic-Formula-shaped model (17 keys, forces against the truth of whole runs), ``tire_burckhardt``
the paper's Burckhardt curve (3 coefficients, mu against slip; ``vecu tirefit``). Both need
scipy, the optional extra ``vecu[fit]``, imported only when a fit runs (``require_scipy``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vecu.tools.cli.errors import UserError

FIT_EXTRA = 'pip install "vecu[fit]"'


def require_scipy() -> Callable[..., Any]:
    """scipy's ``least_squares``, or a UserError naming the extra that installs it."""
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise UserError(f"the tire fit needs scipy, which is not installed: {FIT_EXTRA}") from None
    return least_squares
