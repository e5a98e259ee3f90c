"""``vecu tirefit``: fit Burckhardt c1 c2 c3 (paper eq. 13) to a tire curve, print TOML lines.

The curve is either a CSV file with columns ``slip,mu`` (a header line is required) or samples
of a CommonRoad vehicle's pure-slip Magic Formula (``--commonroad-vehicle N``), longitudinal
(mu = |Fx0| / Fz at slip kappa), lateral (mu = |Fy0| / Fz at tan(alpha) = slip, the paper's
g_t of eq. 8) or both together.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from ecu.observer.tirefit import BurckhardtFit, fit_burckhardt
from tools.errors import UserError

NAME = "tirefit"
HELP = "fit Burckhardt c1 c2 c3 to a tire curve (CSV or CommonRoad Magic Formula)"
DESCRIPTION = __doc__


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--csv", type=Path, metavar="FILE", help="CSV file with columns slip,mu")
    src.add_argument(
        "--commonroad-vehicle",
        type=int,
        metavar="N",
        choices=(1, 2, 3, 4),
        help="sample the Magic Formula of CommonRoad vehicle parameter set N",
    )
    parser.add_argument(
        "--direction",
        choices=("longitudinal", "lateral", "both"),
        default="both",
        help="which Magic Formula curve(s) to fit (default: both)",
    )
    parser.add_argument(
        "--slip-max", type=float, default=0.3, help="largest slip sampled (default 0.3)"
    )
    parser.add_argument("--points", type=int, default=121, help="samples per curve (default 121)")
    parser.add_argument(
        "--fz", type=float, default=None, help="vertical load [N] (default: static, m g / 4)"
    )


def read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(slip, mu) from a CSV file with a header naming the columns slip and mu."""
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}") from None
    if not rows or "slip" not in rows[0] or "mu" not in rows[0]:
        raise UserError(f"{path} must have a header line with columns 'slip' and 'mu'")
    try:
        slip = np.array([float(r["slip"]) for r in rows])
        mu = np.array([float(r["mu"]) for r in rows])
    except (TypeError, ValueError):
        raise UserError(f"{path}: every slip and mu value must be a number") from None
    return slip, mu


def commonroad_samples(
    vehicle: int, direction: str, slip_max: float, points: int, fz: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(slip, mu) samples of a CommonRoad vehicle's pure-slip Magic Formula."""
    from vehiclemodels.utils import tire_model
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    par = setup_vehicle_parameters(vehicle_id=vehicle)
    load = fz if fz is not None else par.m * 9.81 / 4.0
    s = np.linspace(0.0, slip_max, points)
    slips: list[np.ndarray] = []
    mus: list[np.ndarray] = []
    if direction in ("longitudinal", "both"):
        # CommonRoad's kappa is positive in braking (it flips the sign inside); average both
        # sides: the curve carries a small horizontal shift p_hx1.
        brake = [abs(tire_model.formula_longitudinal(k, 0.0, load, par.tire)) for k in s]
        drive = [abs(tire_model.formula_longitudinal(-k, 0.0, load, par.tire)) for k in s]
        slips.append(s)
        mus.append(0.5 * (np.array(brake) + np.array(drive)) / load)
    if direction in ("lateral", "both"):
        lat = [abs(tire_model.formula_lateral(math.atan(k), 0.0, load, par.tire)[0]) for k in s]
        slips.append(s)
        mus.append(np.array(lat) / load)
    return np.concatenate(slips), np.concatenate(mus)


def report_lines(fit: BurckhardtFit, source: str) -> list[str]:
    return [
        f"# Burckhardt fit to {source}: {fit.n} samples, slip 0..{fit.slip_max:g}",
        f"# RMS {fit.rms:.5f}, max error {fit.max_error:.5f}, R^2 {fit.r2:.6f}; "
        f"peak mu {fit.mu_peak:.4f} at slip {fit.slip_peak:.4f}",
        "[tire]",
        *fit.toml_lines(),
    ]


def run(args: argparse.Namespace) -> int:
    if args.slip_max <= 0.0 or args.points < 3:
        raise UserError("--slip-max must be > 0 and --points at least 3")
    if args.csv is not None:
        slip, mu = read_csv(args.csv)
        source = str(args.csv)
    else:
        slip, mu = commonroad_samples(
            args.commonroad_vehicle, args.direction, args.slip_max, args.points, args.fz
        )
        source = f"CommonRoad vehicle {args.commonroad_vehicle} Magic Formula ({args.direction})"
    try:
        fit = fit_burckhardt(slip, mu)
    except ValueError as exc:
        raise UserError(f"cannot fit {source}: {exc}") from None
    print("\n".join(report_lines(fit, source)))
    return 0
