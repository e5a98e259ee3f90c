"""The vehicle data sheet: what a user fills from the car's papers and a weighbridge.

A small TOML file (``TEMPLATE`` is the commented one ``vecu identify --sheet-template``
writes). Keys (SI; ISO 8855 axes):

    name               [-]    a name for the vehicle file
    mass               [kg]   weighbridge, as driven (driver, fuel)
    front_axle_mass    [kg]   weighbridge, front axle; with rear_axle_mass: the CG position
    rear_axle_mass     [kg]   (their sum within ``AXLE_SUM_TOL`` of mass)
    lf                 [m]    CG to front axle (instead of, or besides, the axle masses)
    cg_height          [m]    CG height above ground (an estimate)
    wheelbase          [m]    L = lf + lr
    track_front        [m]    full track widths (the ECU uses half of each)
    track_rear         [m]
    tire               [-]    tire size, e.g. "225/45 R17" (gives the rolling radius)
    rolling_radius     [m]    or the measured one (distance per wheel turn / 2 pi)
    drive              [-]    "FWD", "RWD" or "AWD"
    drive_share_front  [-]    optional: the front share of an AWD's drive torque (0.5)
    steering_ratio     [-]    steering-wheel angle / road-wheel angle
    izz                [kg m^2] optional: yaw inertia (prior: M lf lr, a dynamic index of 1)
    wheel_inertia      [kg m^2] optional: per wheel (prior: ``WHEEL_MASS_PRIOR`` R^2)
    drag_area          [m^2]  optional: Cd A (0: the ECU ignores drag)
    speed_reference    [-]    optional: a [reference] of the mapping in m/s (a foreign log:
                              its speed signal or GNSS) that scales the wheel radii

``load_sheet(path)`` validates every value (finite, in range, consistent) and returns a
``Sheet``; a mistake is one sentence (``UserError``, exit 2).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vecu.common.tomlread import read_toml
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text

G = 9.81  # [m/s^2] the ECU's default gravity (ecu.observer.params)
AXLE_SUM_TOL = 0.02  # [-] axle masses against the mass
LF_TOL = 0.03  # [-] lf from the axle masses against the given lf, share of the wheelbase
DYNAMIC_SHARE = 0.975  # [-] rolling radius per unloaded radius of a radial tire at speed
WHEEL_MASS_PRIOR = 12.0  # [kg] wheel inertia per R^2 (a 20 kg wheel and tire, 0.6 m R^2)
DRIVES = {"FWD": 1.0, "RWD": 0.0, "AWD": 0.5}
# key -> (low, high, unit, required)
RANGES: dict[str, tuple[float, float, str, bool]] = {
    "mass": (300.0, 10000.0, "kg", True),
    "front_axle_mass": (100.0, 6000.0, "kg", False),
    "rear_axle_mass": (100.0, 6000.0, "kg", False),
    "lf": (0.2, 4.0, "m", False),
    "cg_height": (0.2, 1.5, "m", True),
    "wheelbase": (1.5, 5.0, "m", True),
    "track_front": (0.8, 2.5, "m", True),
    "track_rear": (0.8, 2.5, "m", True),
    "rolling_radius": (0.15, 0.7, "m", False),
    "steering_ratio": (5.0, 40.0, "-", True),
    "izz": (100.0, 50000.0, "kg m^2", False),
    "wheel_inertia": (0.2, 10.0, "kg m^2", False),
    "drag_area": (0.0, 5.0, "m^2", False),
    "drive_share_front": (0.0, 1.0, "-", False),
}
TEXT_KEYS = ("name", "tire", "drive", "speed_reference")
TIRE_RE = re.compile(r"^\s*(\d{3})\s*/\s*(\d{2,3})\s*Z?R\s*(\d{2}(?:\.\d)?)\s*$", re.I)

TEMPLATE = """\
# Vehicle data sheet for `vecu identify --drive LOG --sheet THIS_FILE -o car.toml`.
# Fill it from the car's papers and a weighbridge (SI units); delete the optional lines you
# do not know: their priors are stated in the output file.
name = "my_car"

mass = 1500.0              # [kg] weighbridge, as driven (driver and fuel on board)
front_axle_mass = 870.0    # [kg] weighbridge, front axle only (the CG position follows)
rear_axle_mass = 630.0     # [kg] weighbridge, rear axle only (sum within 2 % of mass)
# lf = 1.05                # [m] CG to front axle, instead of the axle masses
cg_height = 0.55           # [m] CG height: an estimate (sedans 0.5-0.6, SUVs 0.65-0.8)

wheelbase = 2.60           # [m]
track_front = 1.50         # [m] full track width, front
track_rear = 1.50          # [m] full track width, rear
tire = "225/45 R17"        # tire size on the car (gives the rolling radius)
# rolling_radius = 0.31    # [m] measured: distance of one wheel turn / (2 pi); wins over tire

drive = "FWD"              # FWD, RWD or AWD
# drive_share_front = 0.5  # [-] AWD only: front share of the drive torque
steering_ratio = 15.5      # [-] steering-wheel angle / road-wheel angle (papers, about 14-18)

# izz = 2300.0             # [kg m^2] yaw inertia (prior: mass lf lr)
# wheel_inertia = 1.2      # [kg m^2] per wheel (prior: 12 kg x rolling radius^2)
# drag_area = 0.65         # [m^2] Cd x frontal area (prior: 0, drag ignored)
# speed_reference = "speed"  # a [reference] of the mapping in m/s (foreign logs): scales radii
"""


@dataclass(frozen=True)
class Sheet:
    """A validated data sheet (module docstring); derived values with their units."""

    path: str
    name: str
    mass: float  # [kg]
    lf: float  # [m]
    lr: float  # [m]
    cg_height: float  # [m]
    wheelbase: float  # [m]
    track_front: float  # [m]
    track_rear: float  # [m]
    rolling_radius: float  # [m] from the tire size or measured
    radius_from: str  # "tire size 225/45 R17" or "measured"
    tire_radius: float | None  # [m] of the tire size when one is given (a check)
    drive: str
    drive_share_front: float  # [-]
    steering_ratio: float  # [-]
    izz: float | None  # [kg m^2]
    wheel_inertia: float | None  # [kg m^2]
    drag_area: float | None  # [m^2]
    speed_reference: str | None
    cg_from: str  # "axle masses", "lf" or "axle masses and lf"

    @property
    def front_axle_load(self) -> float:
        """[N] static front axle load M g lr / L."""
        return self.mass * G * self.lr / self.wheelbase

    @property
    def rear_axle_load(self) -> float:
        """[N] static rear axle load M g lf / L."""
        return self.mass * G * self.lf / self.wheelbase


def tire_radius(size: str) -> float:
    """[m] rolling radius of a tire size "W/A RD" (width mm, aspect %, rim inch):
    ``DYNAMIC_SHARE`` (rim / 2 + W A / 100); ``ValueError`` if it does not parse."""
    m = TIRE_RE.match(size)
    if m is None:
        raise ValueError(size)
    width, aspect, rim = float(m.group(1)), float(m.group(2)), float(m.group(3))
    return DYNAMIC_SHARE * (rim * 0.0254 / 2.0 + width * aspect / 100.0 / 1000.0)


def _num(where: str, doc: dict[str, Any], key: str) -> float | None:
    lo, hi, unit, required = RANGES[key]
    v = doc.get(key)
    if v is None:
        if required:
            raise UserError(f"{where}: missing key '{key}' (a number in [{lo:g}, {hi:g}] {unit})")
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise UserError(f"{where}: '{key}' must be a finite number in {unit}, got {v!r}")
    if not lo <= float(v) <= hi:
        raise UserError(f"{where}: '{key}' = {v!r} is outside [{lo:g}, {hi:g}] {unit}")
    return float(v)


def _text(where: str, doc: dict[str, Any], key: str) -> str | None:
    v = doc.get(key)
    if v is not None and not isinstance(v, str):
        raise UserError(f"{where}: '{key}' must be a string, got {v!r}")
    return v


def parse_sheet(doc: dict[str, Any], where: str) -> Sheet:
    """A ``Sheet`` from a parsed TOML document (``UserError``: one sentence per mistake)."""
    for key in doc:
        if key not in RANGES and key not in TEXT_KEYS:
            raise UserError(
                f"{where}: unknown key '{key}'; the sheet's keys are "
                f"{', '.join((*TEXT_KEYS, *RANGES))}"
            )
    v = {k: _num(where, doc, k) for k in RANGES}
    t = {k: _text(where, doc, k) for k in TEXT_KEYS}
    mass, wb = v["mass"], v["wheelbase"]
    assert mass is not None and wb is not None
    fa, ra, lf_given = v["front_axle_mass"], v["rear_axle_mass"], v["lf"]
    if (fa is None) != (ra is None):
        raise UserError(f"{where}: give both front_axle_mass and rear_axle_mass, or lf instead")
    if fa is None and lf_given is None:
        raise UserError(f"{where}: the CG position is missing: give the axle masses or lf")
    lf = lf_given
    cg_from = "lf"
    if fa is not None and ra is not None:
        if abs(fa + ra - mass) > AXLE_SUM_TOL * mass:
            raise UserError(
                f"{where}: the axle masses sum to {fa + ra:.0f} kg, not the mass {mass:.0f} kg "
                f"within {AXLE_SUM_TOL:.0%}; weigh again or correct one of them"
            )
        lf_axles = wb * ra / (fa + ra)
        if lf_given is not None and abs(lf_axles - lf_given) > LF_TOL * wb:
            raise UserError(
                f"{where}: lf = {lf_given:g} m contradicts the axle masses, which put the CG "
                f"{lf_axles:.3f} m behind the front axle; drop one of them or correct it"
            )
        lf = lf_axles if lf_given is None else lf_given
        cg_from = "axle masses" if lf_given is None else "lf (the axle masses agree)"
    assert lf is not None
    if not 0.15 * wb < lf < 0.85 * wb:
        raise UserError(
            f"{where}: lf = {lf:.3f} m puts the CG outside the middle 70 % of the "
            f"wheelbase {wb:g} m; check the axle masses"
        )
    size = t["tire"]
    r_tire = None
    if size is not None:
        try:
            r_tire = tire_radius(size)
        except ValueError:
            raise UserError(
                f'{where}: tire = "{size}" is not a tire size such as "225/45 R17"'
            ) from None
    r = v["rolling_radius"]
    if r is None and r_tire is None:
        raise UserError(f"{where}: give tire (the size) or rolling_radius [m]")
    radius = r if r is not None else r_tire
    assert radius is not None
    drive = (t["drive"] or "").upper()
    if drive not in DRIVES:
        raise UserError(f"{where}: drive must be FWD, RWD or AWD, got {t['drive']!r}")
    share = v["drive_share_front"]
    if share is not None and drive != "AWD":
        raise UserError(f'{where}: drive_share_front is for drive = "AWD" only')
    return Sheet(
        path=where,
        name=t["name"] or Path(where).stem,
        mass=mass,
        lf=lf,
        lr=wb - lf,
        cg_height=float(v["cg_height"] or 0.0),
        wheelbase=wb,
        track_front=float(v["track_front"] or 0.0),
        track_rear=float(v["track_rear"] or 0.0),
        rolling_radius=radius,
        radius_from="measured" if r is not None else f"tire size {size}",
        tire_radius=r_tire,
        drive=drive,
        drive_share_front=share if share is not None else DRIVES[drive],
        steering_ratio=float(v["steering_ratio"] or 0.0),
        izz=v["izz"],
        wheel_inertia=v["wheel_inertia"],
        drag_area=v["drag_area"],
        speed_reference=t["speed_reference"],
        cg_from=cg_from,
    )


def load_sheet(path: str | Path) -> Sheet:
    """Read and validate a data sheet file (module docstring)."""
    text = read_text(path, "--sheet")  # missing, binary, non-UTF-8, a folder: one sentence
    try:
        doc = read_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"--sheet {path} is not valid TOML ({exc})") from None
    return parse_sheet(doc, f"--sheet {path}")
