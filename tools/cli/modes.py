"""The ``--mode`` option of the commands that run the ECU (run, ecu, replay, hil-check).

``auto`` (the default) picks the best mode the vehicle's parameters allow: ``ekf`` when the
parameter file has an ``[estimator]`` section (written by ``vecu identify``), else ``paper``.
"""

from __future__ import annotations

import argparse

# ecu.observer.MODE_NAMES, written out: the ECU's package loads numba, and ``--help`` must not
# (tests/cli/test_light_imports.py checks that the two agree)
MODE_NAMES = ("paper", "extended", "ekf")
CHOICES = ("auto", *MODE_NAMES)
HELP = (
    "observer mode: ekf (the extended Kalman filter beyond the paper: sensor offsets, torque "
    "ramps, dynamic loads, a quality per estimate), paper (the paper's eq. 47/48, faithful), "
    "extended (the paper's observer with yaw-rate and ay corrections) or auto (default: ekf "
    "when the vehicle's parameters have an [estimator] section, else paper)"
)


def add_mode_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mode", choices=CHOICES, default="auto", help=HELP)


def resolve_mode(name: str, params: str) -> int:
    """The mode number for ``--mode NAME`` with the vehicle parameters ``params``."""
    from vecu.ecu.observer import MODE_EKF, MODE_NAMES, load_params

    if name == "auto":
        return MODE_EKF if load_params(params).has_estimator else MODE_NAMES.index("paper")
    return MODE_NAMES.index(name)
