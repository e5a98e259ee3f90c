"""``vecu tirefit``: fit Burckhardt c1 c2 c3 (paper eq. 13) to a tire curve, print TOML lines.

The curve is either a CSV file with columns ``slip,mu`` (a header line is required) or samples
of a CommonRoad vehicle's pure-slip Magic Formula (``--commonroad-vehicle N``), longitudinal
(mu = |Fx0| / Fz at slip kappa), lateral (mu = |Fy0| / Fz at tan(alpha) = slip, the paper's
g_t of eq. 8), both pure curves together, or ``combined``: a grid of (kappa, tan alpha) through
the Magic Formula's combined-slip functions (what CommonRoad's multi-body model computes),
fitted through the paper's eq. 15 (``fit_burckhardt_combined``).

The fit needs scipy, an optional extra: pip install "vecu[fit]".
"""

from __future__ import annotations

import argparse
import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.tools.cli.argtypes import float_range, int_range
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text

if TYPE_CHECKING:  # numpy and the fit are imported by the functions that use them
    import numpy as np

    from vecu.tools.identify.tire_burckhardt import BurckhardtFit

NAME = "tirefit"
HELP = "fit Burckhardt c1 c2 c3 to a tire curve (CSV or CommonRoad Magic Formula)"
DESCRIPTION = (__doc__ or "").replace("``", "")  # the help shows plain names
CSV_LIMIT = 10.0  # [-] largest |slip| and |mu| of a CSV curve (a real tire's mu is below ~3)
MAX_POINTS = 1000  # samples per curve (the combined grid is points^2 / 4 Magic Formula calls)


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
        choices=("longitudinal", "lateral", "both", "combined"),
        default="combined",
        help="which Magic Formula curve(s) to fit (default: combined)",
    )
    parser.add_argument(
        "--slip-max",
        type=float_range(0.0, 1.0, lo_open=True),
        default=0.3,
        help="largest slip sampled, in (0, 1] (default 0.3)",
    )
    parser.add_argument(
        "--points",
        type=int_range(3, MAX_POINTS),
        default=121,
        help=f"samples per curve, 3 .. {MAX_POINTS} (default 121)",
    )
    parser.add_argument(
        "--fz",
        type=float_range(0.0, 1e6, lo_open=True, unit="N"),
        default=None,
        help="vertical load [N], > 0 (default: static, m g / 4)",
    )


def read_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(slip, mu) from a CSV file with a header naming the columns slip and mu."""
    import numpy as np

    try:
        rows = list(csv.DictReader(io.StringIO(read_text(path, "--csv"), newline="")))
    except csv.Error as exc:
        raise UserError(f"--csv: {str(path)!r} is not a CSV file ({exc})") from None
    if not rows or "slip" not in rows[0] or "mu" not in rows[0]:
        raise UserError(f"{path} must have a header line with columns 'slip' and 'mu'")
    try:
        slip = np.array([float(r["slip"]) for r in rows])
        mu = np.array([float(r["mu"]) for r in rows])
    except (TypeError, ValueError):
        raise UserError(f"{path}: every slip and mu value must be a number") from None
    for name, v in (("slip", slip), ("mu", mu)):
        beyond = np.flatnonzero(np.abs(v) > CSV_LIMIT)  # NaN rows are left out of the fit
        if beyond.size:
            i = int(beyond[0])
            raise UserError(
                f"{path}: {name} {v[i]:g} in data row {i + 1} is beyond +-{CSV_LIMIT:g}; "
                "slip is a ratio (or tan alpha), mu a friction coefficient"
            )
    return slip, mu


def commonroad_samples(
    vehicle: int, direction: str, slip_max: float, points: int, fz: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(slip, mu) samples of a CommonRoad vehicle's pure-slip Magic Formula."""
    import numpy as np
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


def commonroad_combined(
    vehicle: int, slip_max: float, points: int, fz: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(g_l, g_t, mu_x, mu_y) on a grid of the Magic Formula with combined slip (braking side)."""
    import numpy as np
    from vehiclemodels.utils import tire_model
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    par = setup_vehicle_parameters(vehicle_id=vehicle)
    load = fz if fz is not None else par.m * 9.81 / 4.0
    n = max(round(math.sqrt(points)), 3)
    grid = np.linspace(0.0, slip_max, n)
    gl, gt, mx, my = [], [], [], []
    for kappa in grid:
        for tan_a in grid:
            alpha = math.atan(tan_a)
            f0x = tire_model.formula_longitudinal(kappa, 0.0, load, par.tire)
            fx = tire_model.formula_longitudinal_comb(kappa, alpha, f0x, par.tire)
            f0y, mu_y = tire_model.formula_lateral(alpha, 0.0, load, par.tire)
            fy = tire_model.formula_lateral_comb(kappa, alpha, 0.0, mu_y, load, f0y, par.tire)
            gl.append(kappa)
            gt.append(tan_a)
            mx.append(abs(fx) / load)
            my.append(abs(fy) / load)
    return np.array(gl), np.array(gt), np.array(mx), np.array(my)


def report_lines(fit: BurckhardtFit, source: str) -> list[str]:
    return [
        f"# Burckhardt fit to {source}: {fit.n} samples, slip 0..{fit.slip_max:g}",
        f"# RMS {fit.rms:.5f}, max error {fit.max_error:.5f}, R^2 {fit.r2:.6f}; "
        f"peak mu {fit.mu_peak:.4f} at slip {fit.slip_peak:.4f}",
        "[tire]",
        *fit.toml_lines(),
    ]


def run(args: argparse.Namespace) -> int:
    from vecu.tools.identify import require_scipy
    from vecu.tools.identify.tire_burckhardt import fit_burckhardt, fit_burckhardt_combined

    require_scipy()  # before any sampling: one sentence naming the extra
    source = str(args.csv) if args.csv is not None else "the Magic Formula samples"
    try:
        if args.csv is not None:
            fit = fit_burckhardt(*read_csv(args.csv))
        elif args.direction == "combined":
            samples = commonroad_combined(
                args.commonroad_vehicle, args.slip_max, args.points**2 // 4 or 9, args.fz
            )
            fit = fit_burckhardt_combined(*samples)
            source = f"CommonRoad vehicle {args.commonroad_vehicle} Magic Formula (combined slip)"
        else:
            slip, mu = commonroad_samples(
                args.commonroad_vehicle, args.direction, args.slip_max, args.points, args.fz
            )
            fit = fit_burckhardt(slip, mu)
            source = (
                f"CommonRoad vehicle {args.commonroad_vehicle} Magic Formula ({args.direction})"
            )
    except ValueError as exc:
        raise UserError(f"cannot fit {source}: {exc}") from None
    print("\n".join(report_lines(fit, source)))
    return 0
