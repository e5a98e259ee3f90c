"""The drive against the data sheet: what contradicts it, loudly.

Each check compares something the drive measures with what the sheet implies; a failed one
is a ``Mismatch`` (``vecu identify`` prints it on stderr and exits 1 unless
``--accept-mismatch``). Thresholds are wide enough for sensor noise and manufacturing
spread, narrow enough for a wrong entry:

    yaw-rate gain     gyro against the rear wheels' kinematic yaw rate (v_RR - v_RL) / T_r
                      [rad/s] in steady, moderate turns (``AX_QUIET``, ``AY_QUIET``): a slope
                      outside 1 +- ``GAIN_TOL`` is a wrong track width
                      (or wheel radius) on the sheet
    radius            the wheels' radius against the tire size (both given: ``RADIUS_TOL``),
                      or against the speed reference (``RADIUS_TOL``)
    wheel spread      the four radii more than ``SPREAD_TOL`` apart: tires of two sizes
    stiffness         K_x, K_y per unit load outside the physical range of passenger tires
                      (``priors.STIFFNESS_RANGE``): a wrong mass or axle split makes the
                      loads and the forces disagree (only where the yaw inertia comes from
                      the sheet: with the prior M lf lr the mass cancels out, see below)
    drive layout      the sheet's driven axle turning slower than its free one under drive
                      (a negative slip stiffness): the layout on the sheet is wrong
    CG height         h / mean track outside ``H_TRACK`` (sedans about 0.35-0.45, SUVs
                      0.45-0.55): a plausibility bound, not a measurement

What no check can see: the mass and the CG height are not observable from four wheel
speeds, an IMU and a steering angle (every force the fits use is M a, every load M g
times a geometric share: M cancels; the height enters only the load transfer, which no
sensor here measures). A mass wrong together with its axle masses passes; a CG height
inside the plausible band passes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive import priors
from vecu.tools.identify.drive.calibrate import Calibration
from vecu.tools.identify.drive.kinematics import prepare, smooth
from vecu.tools.identify.drive.source import DriveTable

GAIN_TOL = 0.12  # [-] (the plant: 1.03 on vehicle 2, 0.93 on vehicle 1 with the right tracks)
RADIUS_TOL = 0.03  # [-]
SPREAD_TOL = 0.02  # [-]
H_TRACK = (0.25, 0.55)  # [-]
MIN_RATE = 0.05  # [rad/s] rows whose |yaw rate| is above, for the gain
AX_QUIET = 0.3  # [m/s^2] and |dV/dt| below (a braked or driven inner wheel slips)
MIN_ROWS = 50  # rows the gain needs (else it is not checked: said in the output)
AY_QUIET = 5.0  # [m/s^2] and |r V| below (an unloaded inner wheel slips)


@dataclass(frozen=True)
class Mismatch:
    what: str
    text: str


def yaw_gain(cal: Calibration, drives: Sequence[DriveTable]) -> tuple[float | None, int]:
    """(slope of the gyro on (v_RR - v_RL) / T_r, rows) over turning rows."""
    xs, ys = [], []
    for tb in drives:
        p = prepare(tb, cal.sheet, cal.straight.radii, cal.straight.r_offset)
        rw = smooth((p.v[:, 3] - p.v[:, 2]) / cal.sheet.track_rear)
        m = p.ok & (np.abs(p.r) > MIN_RATE) & (np.abs(p.dspeed) < AX_QUIET)
        m &= np.abs(p.r * p.speed) < AY_QUIET
        xs.append(rw[m])
        ys.append(p.r[m])
    x, y = np.concatenate(xs), np.concatenate(ys)
    if x.size < MIN_ROWS:
        return None, int(x.size)
    return float(x @ y / (x @ x)), int(x.size)


def mismatches(cal: Calibration, drives: Sequence[DriveTable]) -> list[Mismatch]:
    """Every contradiction between the drive and the sheet (module docstring)."""
    s, out = cal.sheet, []
    gain, n = yaw_gain(cal, drives)
    if gain is None:
        cal.lacks.append(
            f"the track check did not run: {n} rows of steady, moderate turns "
            f"({MIN_ROWS} needed); drive a steady 0.2-0.4 g bend"
        )
    if gain is not None and abs(gain - 1.0) > GAIN_TOL:
        out.append(
            Mismatch(
                "track_rear",
                (
                    f"the gyro reads {gain:.3f} times the rear wheels' yaw rate over the sheet's "
                    "rear "
                    f"track {s.track_rear:g} m ({n} rows): the track (or the radius) on the sheet "
                    "is "
                    f"wrong; the wheels imply a track of {s.track_rear / gain:.3f} m"
                ),
            )
        )
    if s.tire_radius is not None and s.radius_from == "measured":
        d = s.rolling_radius / s.tire_radius - 1.0
        if abs(d) > RADIUS_TOL:
            out.append(
                Mismatch(
                    "rolling_radius",
                    (
                        f"the sheet's rolling_radius {s.rolling_radius:g} m is {d:+.1%} off its "
                        "tire "
                        f"size's {s.tire_radius:.3f} m"
                    ),
                )
            )
    st = cal.straight
    if st.reference_ratio is not None and abs(st.reference_ratio - 1.0) > RADIUS_TOL:
        out.append(
            Mismatch(
                "rolling_radius",
                (
                    f"against the speed reference the wheels roll {st.reference_ratio:.3f} times "
                    "the "
                    f"sheet's radius ({s.radius_from}, {s.rolling_radius:.3f} m): another tire "
                    "size "
                    "or a wrong reference"
                ),
            )
        )
    r = np.array(st.radii)
    if r.max() / r.min() - 1.0 > SPREAD_TOL:
        out.append(
            Mismatch(
                "rolling_radius",
                (
                    f"the wheels' radii spread {r.max() / r.min() - 1.0:.1%} "
                    f"({', '.join(f'{x:.4f}' for x in r)} m): tires of different sizes or a soft "
                    "tire"
                ),
            )
        )
    kd = cal.slip.drive
    if kd.value is not None and kd.value < 0.0 and s.drive in ("RWD", "FWD"):
        other = "FWD" if s.drive == "RWD" else "RWD"
        out.append(
            Mismatch(
                "drive",
                f"under drive the sheet's free axle turns faster than its driven one ({kd.rows} "
                f'rows): the car is not {s.drive}; give drive = "{other}" or "AWD"',
            )
        )
    for key, (lo, hi) in priors.STIFFNESS_RANGE.items():
        p = cal.params.get(f"estimator.tire.{key}")
        if p is not None and p.source == "drive" and not lo <= float(p.value) <= hi:
            out.append(
                Mismatch(
                    key,
                    (
                        f"the drive implies a {key.replace('_', ' ')} of {float(p.value):.1f} per "
                        "unit "
                        f"load, outside {lo:g}..{hi:g} of passenger tires: the sheet's mass or "
                        "axle "
                        "masses do not fit the car's forces"
                    ),
                )
            )
    ratio = s.cg_height / ((s.track_front + s.track_rear) / 2.0)
    if not H_TRACK[0] <= ratio <= H_TRACK[1]:
        out.append(
            Mismatch(
                "cg_height",
                (
                    f"the sheet's CG height {s.cg_height:g} m is {ratio:.2f} of the mean track, "
                    "outside "
                    f"{H_TRACK[0]:g}..{H_TRACK[1]:g} of road cars: check it"
                ),
            )
        )
    return out
