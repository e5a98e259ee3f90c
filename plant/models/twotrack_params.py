"""Parameters of the plant's two-track model: the ``[twotrack]`` table of the plant's file.

``plant/params/vehicle<N>.toml`` (CommonRoad vehicle N; its top-level keys are the actuators',
``plant.actuators.load_plant_params``) holds the two-track model's values in a ``[twotrack]``
table. ``load_twotrack_params(vehicle)`` validates them (type and a unit-sane range; a bad value
raises ``common.errors.ConfigError`` with one sentence naming the file and the key) and returns a
frozen ``TwoTrackParams``; ``TwoTrackParams.arrays(f_rr)`` gives the kernels' ``veh`` vector and
wheel table (``plant.models.twotrack_eqs``).

Keys (SI units). Per-wheel values may be one number (all wheels), ``[front, rear]`` or
``[FL, FR, RL, RR]`` (every wheel its own parameters, erratum 7):
    mass [kg], izz [kg m^2], lf, lr [m] (CG to the front / rear axle), half_track_front,
    half_track_rear [m], cg_height [m]; gravity [m/s^2] (9.81), drag_area [m^2] (Cd A, 0),
    air_density [kg/m^3] (1.2), slip_speed_min [m/s] (1.0: slip-denominator and relaxation-speed
    guard), slip_max [-] (1.0: largest resultant slip mu is evaluated at);
    per wheel: wheel_inertia [kg m^2], rolling_radius [m], loaded_radius [m] (rolling_radius),
    sigma_x, sigma_y [m] (relaxation lengths), c1, c2, c3 [-] (Burckhardt, eq. 13).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from vecu.common.checks import number, per_wheel
from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml_file
from vecu.plant.models import twotrack_eqs as E

PARAMS_DIR = Path(__file__).parents[1] / "params"
TABLE = "twotrack"
WHEELS = ("FL", "FR", "RL", "RR")

# key -> (low, high, unit, default or None when required)
_SCALARS: dict[str, tuple[float, float, str, float | None]] = {
    "mass": (100.0, 50000.0, "kg", None),
    "izz": (10.0, 1.0e6, "kg m^2", None),
    "lf": (0.1, 10.0, "m", None),
    "lr": (0.1, 10.0, "m", None),
    "half_track_front": (0.2, 2.0, "m", None),
    "half_track_rear": (0.2, 2.0, "m", None),
    "cg_height": (0.05, 3.0, "m", None),
    "gravity": (9.0, 10.5, "m/s^2", 9.81),
    "drag_area": (0.0, 20.0, "m^2", 0.0),
    "air_density": (0.5, 1.5, "kg/m^3", 1.2),
    "slip_speed_min": (0.01, 10.0, "m/s", 1.0),
    "slip_max": (0.1, 10.0, "-", 1.0),
}
_WHEEL: dict[str, tuple[float, float, str, str | None]] = {
    "wheel_inertia": (0.05, 50.0, "kg m^2", None),
    "rolling_radius": (0.1, 1.5, "m", None),
    "loaded_radius": (0.1, 1.5, "m", "rolling_radius"),
    "sigma_x": (0.005, 5.0, "m", None),
    "sigma_y": (0.005, 5.0, "m", None),
    "c1": (0.05, 3.0, "-", None),
    "c2": (0.5, 500.0, "-", None),
    "c3": (0.0, 2.0, "-", None),
}
Wheels = tuple[float, float, float, float]


@dataclass(frozen=True)
class TwoTrackParams:
    """Validated two-track values of one vehicle (SI; per-wheel tuples are FL, FR, RL, RR)."""

    source: str
    mass: float
    izz: float
    lf: float
    lr: float
    half_track_front: float
    half_track_rear: float
    cg_height: float
    gravity: float
    drag_area: float
    air_density: float
    slip_speed_min: float
    slip_max: float
    wheel_inertia: Wheels
    rolling_radius: Wheels
    loaded_radius: Wheels
    sigma_x: Wheels
    sigma_y: Wheels
    c1: Wheels
    c2: Wheels
    c3: Wheels

    @property
    def wheelbase(self) -> float:
        """L = lf + lr [m]."""
        return self.lf + self.lr

    def arrays(self, rolling_resistance: float) -> tuple[np.ndarray, np.ndarray]:
        """(veh, wh): the kernels' vehicle vector (``V_*``) and wheel table (``wh[k, W_*]``)."""
        veh = np.zeros(E.N_V)
        veh[E.V_MASS] = self.mass
        veh[E.V_IZZ] = self.izz
        veh[E.V_DRAG] = 0.5 * self.air_density * self.drag_area
        veh[E.V_GUARD] = self.slip_speed_min
        veh[E.V_SLIP_CAP] = self.slip_max
        veh[E.V_ROLL_RES] = rolling_resistance
        m, h, g, lf, lr = self.mass, self.cg_height, self.gravity, self.lf, self.lr
        wb = self.wheelbase
        wh = np.zeros((4, E.N_W))
        for k in range(4):
            front = k < 2
            half_track = self.half_track_front if front else self.half_track_rear
            left = k % 2 == 0
            wh[k, E.W_POS_X] = lf if front else -lr
            wh[k, E.W_POS_Y] = half_track if left else -half_track
            for col, vals in (
                (E.W_INERTIA, self.wheel_inertia),
                (E.W_R_ROLL, self.rolling_radius),
                (E.W_R_LOAD, self.loaded_radius),
                (E.W_SIGMA_X, self.sigma_x),
                (E.W_SIGMA_Y, self.sigma_y),
                (E.W_C1, self.c1),
                (E.W_C2, self.c2),
                (E.W_C3, self.c3),
            ):
                wh[k, col] = vals[k]
            # Eq. 16 (erratum 4: E is the half-track, so the lateral transfer is over 2 E):
            # static share of the axle, pitch transfer M h ax / L split over two wheels, roll
            # transfer (axle share) M h ay / (2 E), off the inner (left in a left turn) wheel.
            axle_share = (lr if front else lf) / wb
            wh[k, E.W_FZ_STATIC] = axle_share * m * g / 2.0
            wh[k, E.W_FZ_PER_AX] = (-1.0 if front else 1.0) * m * h / (2.0 * wb)
            wh[k, E.W_FZ_PER_AY] = (-1.0 if left else 1.0) * axle_share * m * h / (2.0 * half_track)
        return veh, wh


def twotrack_params_from_dict(doc: dict[str, Any], path: str = "<dict>") -> TwoTrackParams:
    """Validate a parsed plant parameter file's ``[twotrack]`` table."""
    table = doc.get(TABLE)
    if not isinstance(table, dict):
        raise ConfigError(
            f"{path}: the two-track model needs a [{TABLE}] table (mass, izz, lf, lr, ...)"
        )
    known = {"source", *_SCALARS, *_WHEEL}
    for key in table:
        if key not in known:
            raise ConfigError(
                f"{path}: unknown field '{TABLE}.{key}'; expected one of {sorted(known)}"
            )
    out: dict[str, Any] = {"source": str(table.get("source", ""))}
    for key, (lo, hi, unit, default) in _SCALARS.items():
        val = table.get(key, default)
        if val is None:
            raise ConfigError(
                f"{path}: field '{TABLE}.{key}' is missing (a number in [{lo}, {hi}] {unit})"
            )
        out[key] = number(path, f"{TABLE}.{key}", val, lo, hi, unit, "field")
    for key, (lo, hi, unit, same_as) in _WHEEL.items():
        val = table.get(key)
        if val is None:
            if same_as is None:
                raise ConfigError(
                    f"{path}: field '{TABLE}.{key}' is missing "
                    f"(a number in [{lo}, {hi}] {unit}, per axle or per wheel)"
                )
            out[key] = out[same_as]
            continue
        out[key] = per_wheel(path, f"{TABLE}.{key}", val, lo, hi, unit, "field")
    for k in range(4):
        c1, c2, c3 = out["c1"][k], out["c2"][k], out["c3"][k]
        if c1 * c2 <= c3:
            raise ConfigError(
                f"{path}: the Burckhardt coefficients of wheel {WHEELS[k]} have no rising branch "
                f"(c1*c2 = {c1 * c2:g} must exceed c3 = {c3:g})"
            )
    assert {f.name for f in fields(TwoTrackParams)} == set(out)
    return TwoTrackParams(**out)


def load_twotrack_params(vehicle: int) -> TwoTrackParams:
    """The ``[twotrack]`` table of ``plant/params/vehicle<vehicle>.toml``, validated."""
    path = PARAMS_DIR / f"vehicle{vehicle}.toml"
    if not path.is_file():
        have = sorted(p.stem.removeprefix("vehicle") for p in PARAMS_DIR.glob("vehicle*.toml"))
        raise ConfigError(
            f"no two-track parameters for vehicle {vehicle!r} ({path} is missing); "
            f"available: {', '.join(have)}"
        )
    try:
        doc = read_toml_file(path)  # binary, not UTF-8, too large: a TOMLDecodeError too
    except OSError as exc:
        raise ConfigError(f"cannot read {path} ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    return twotrack_params_from_dict(doc, str(path))
