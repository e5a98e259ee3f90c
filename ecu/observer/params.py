"""Vehicle, tire and observer parameters: one TOML file per vehicle, validated, flattened.

``load_params(name_or_path)`` reads ``ecu/observer/params/<name>.toml`` (or a path), checks every
value (type and a unit-sane range) and returns a frozen ``VehicleParams``. A missing or wrong
value raises ``common.errors.ConfigError`` with one sentence naming the file, the key, what was
wrong and the expected range. ``VehicleParams.to_array()`` gives the float64 array the kernels read
through the ``P_*`` slots below.

Per-wheel values (inertia, radii, relaxation lengths, Burckhardt c1 c2 c3) may be written as a
scalar (all wheels), ``[front, rear]`` (per axle) or ``[FL, FR, RL, RR]``; the paper gives every
wheel its own parameters (erratum 7), so the array always holds 4 slots per quantity.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from vecu.common.checks import number, per_wheel
from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml_file
from vecu.ecu.blocks import Block
from vecu.ecu.observer.ekf_params import P_K0, P_K_END, parse_estimator

PARAMS_DIR = Path(__file__).with_name("params")

# ---- slots of the parameter array (scalars, then 4-slot per-wheel blocks; ``ecu.blocks``) ------
PARAM_BLOCK = _p = Block("p: vehicle, tire and observer parameters", capacity=P_K0)
P_M = _p.add("P_M", 1, "kg", "total mass M_V")
P_IZZ = _p.add("P_IZZ", 1, "kg m^2", "yaw inertia")
P_LF = _p.add("P_LF", 1, "m", "CG to front axle")
P_LR = _p.add("P_LR", 1, "m", "CG to rear axle")
P_EF = _p.add("P_EF", 1, "m", "front half-track")
P_ER = _p.add("P_ER", 1, "m", "rear half-track")
P_H = _p.add("P_H", 1, "m", "CG height")
P_G = _p.add("P_G", 1, "m/s^2", "gravity")
P_STEER_RATIO = _p.add("P_STEER_RATIO", 1, "-", "steering-wheel angle / road-wheel angle")
P_REAR_TOE = _p.add("P_REAR_TOE", 1, "rad", "rear toe-in per wheel (RL steered right, RR left)")
P_DRAG = _p.add("P_DRAG", 1, "kg/m", "0.5 rho Cd A: F_drag = P_DRAG Vx |Vx| (erratum 9)")
P_F_RR = _p.add(
    "P_F_RR", 1, "-", "rolling-resistance coefficient (part of T, used by plants to form T)"
)
P_THETA = _p.add("P_THETA", 1, "1/s", "high-gain tuning theta")
P_INTEGRATOR = _p.add("P_INTEGRATOR", 1, "-", "0 explicit Euler, 1 RK4")
P_V_LOW = _p.add("P_V_LOW", 1, "m/s", "below it T^ is frozen and flagged not observable")
P_V_MIN = _p.add("P_V_MIN", 1, "m/s", "guard of slip denominators and relaxation speed")
P_G_MAX = _p.add(
    "P_G_MAX", 1, "-", "resultant slip at which mu(g) is evaluated at most (locked wheel = 1)"
)
P_CONV_TOL = _p.add(
    "P_CONV_TOL", 1, "rad/s", "innovation below which the observer counts as converging"
)
P_CONV_TIME = _p.add("P_CONV_TIME", 1, "s", "how long the innovation must stay small for CONVERGED")
P_EXT_K_R = _p.add("P_EXT_K_R", 1, "1/s", "extended mode: yaw-rate error injection into r^")
P_EXT_K_VY = _p.add(
    "P_EXT_K_VY", 1, "-", "extended mode: blend of the measured ay into dVy^ (0 model .. <1)"
)
P_EXT_K_FY = _p.add("P_EXT_K_FY", 1, "1/s", "extended mode: ay error correction of Fy^")
P_EXT_K_RVY = _p.add("P_EXT_K_RVY", 1, "m", "extended mode: yaw-rate error injection into Vy^")
P_LOAD_TAU = _p.add(
    "P_LOAD_TAU", 1, "s", "extended mode: lag of the load transfer (suspension dynamics)"
)
P_ROLL_SHARE_F = _p.add(
    "P_ROLL_SHARE_F", 1, "-", "extended mode: front share of the lateral load transfer"
)
P_IW = _p.add("P_IW", 4, "kg m^2", "wheel inertias")
P_RR = _p.add("P_RR", 4, "m", "rolling radii (slip, eq. 4)")
P_RL = _p.add("P_RL", 4, "m", "loaded radii (moment of Fx, eq. 2)")
P_SIGX = _p.add("P_SIGX", 4, "m", "longitudinal relaxation lengths")
P_SIGY = _p.add("P_SIGY", 4, "m", "lateral relaxation lengths")
P_C1 = _p.add("P_C1", 4, "-", "Burckhardt c1")
P_C2 = _p.add("P_C2", 4, "-", "Burckhardt c2")
P_C3 = _p.add("P_C3", 4, "-", "Burckhardt c3")
P_GPEAK = _p.add(
    "P_GPEAK", 4, "-", "resultant slip of the friction peak, derived: ln(c1 c2 / c3) / c2"
)
P_EXT_H = _p.add("P_EXT_H", 1, "m", "extended mode: effective height of the lateral load transfer")
P_ROLL_GRAD = _p.add(
    "P_ROLL_GRAD", 1, "rad/(m/s^2)", "extended mode: body roll per lateral acceleration"
)
P_PITCH_GRAD = _p.add(
    "P_PITCH_GRAD", 1, "rad/(m/s^2)", "extended mode: nose-down pitch per deceleration"
)
P_EXT_K_FX = _p.add(
    "P_EXT_K_FX", 1, "1/s", "extended mode: ax error correction of Fx^ (force balance)"
)
P_EXT_SIGX = _p.add(
    "P_EXT_SIGX", 4, "m", "extended mode: longitudinal relaxation lengths (noise low-pass)"
)
P_EXT_AX_TAU = _p.add(
    "P_EXT_AX_TAU", 1, "s", "extended mode: time constant of the accelerometer-offset estimate"
)
P_EXT_K_VX = _p.add(
    "P_EXT_K_VX", 1, "-", "extended mode: blend of the measured ax into dVx^ (0 model .. <1)"
)
# the ekf mode's block (ecu.observer.ekf_params.EKF_PARAM_BLOCK) follows, from P_K0 on
N_P = _p.close(globals(), exact=True)
N_P_ALL = P_K_END  # length of the parameter array the kernels get

INTEGRATORS = {"euler": 0, "rk4": 1}

# key -> (section, expected type, low, high, unit/meaning, default or None if required)
_SCALARS: dict[str, tuple[str, str, float, float, str, Any]] = {
    "mass": ("vehicle", "float", 100.0, 50000.0, "kg", None),
    "izz": ("vehicle", "float", 10.0, 1.0e6, "kg m^2", None),
    "lf": ("vehicle", "float", 0.1, 10.0, "m", None),
    "lr": ("vehicle", "float", 0.1, 10.0, "m", None),
    "half_track_front": ("vehicle", "float", 0.2, 2.0, "m", None),
    "half_track_rear": ("vehicle", "float", 0.2, 2.0, "m", None),
    "cg_height": ("vehicle", "float", 0.05, 3.0, "m", None),
    "steering_ratio": ("vehicle", "float", 1.0, 50.0, "-", None),
    "rear_toe_in": ("vehicle", "float", -0.05, 0.05, "rad", 0.0),
    "gravity": ("vehicle", "float", 9.0, 10.5, "m/s^2", 9.81),
    "drag_area": ("vehicle", "float", 0.0, 20.0, "m^2 (Cd times frontal area)", 0.0),
    "air_density": ("vehicle", "float", 0.5, 1.5, "kg/m^3", 1.2),
    "rolling_resistance": ("vehicle", "float", 0.0, 0.1, "-", 0.0),
    "g_max": ("tire", "float", 0.1, 10.0, "-", 1.0),
    "theta": ("observer", "float", 1.0, 1000.0, "1/s", None),
    "low_speed": ("observer", "float", 0.0, 10.0, "m/s", 1.0),
    "slip_speed_min": ("observer", "float", 0.01, 10.0, "m/s", 1.0),
    # 3.5x the ABS noise of a toothed wheel (~0.1 rad/s): the paper mode's low-passed max
    # innovation sits at 0.08-0.11 rad/s on the realistic sensors and reaches 0.25-0.4 while
    # T^ re-converges after a torque step (0.1, the old default, was never met on real noise)
    "conv_tol": ("observer", "float", 1e-4, 10.0, "rad/s", 0.35),
    "conv_time": ("observer", "float", 0.0, 10.0, "s", 0.3),
    "ext_gain_yaw": ("observer", "float", 0.0, 1000.0, "1/s", 2.0),
    "ext_gain_vy": ("observer", "float", 0.0, 0.9, "- (blend, < 1 keeps the model's damping)", 0.5),
    "ext_gain_fy": ("observer", "float", 0.0, 1000.0, "1/s", 5.0),
    "ext_gain_yaw_vy": ("observer", "float", -100.0, 100.0, "m", 0.0),
    "load_tau": ("observer", "float", 0.0, 2.0, "s", 0.05),
    "roll_share_front": ("observer", "float", 0.0, 1.0, "-", -1.0),
    "load_height": ("observer", "float", 0.05, 3.0, "m", -1.0),
    "roll_gradient": ("observer", "float", 0.0, 0.2, "rad per m/s^2", 0.0),
    "pitch_gradient": ("observer", "float", 0.0, 0.2, "rad per m/s^2", 0.0),
    "ext_gain_fx": ("observer", "float", 0.0, 1000.0, "1/s", 0.0),
    "ax_offset_tau": ("observer", "float", 0.0, 100.0, "s (0: no offset estimate)", 0.0),
    "ext_gain_vx": ("observer", "float", 0.0, 0.9, "- (blend, < 1 keeps the wheel anchor)", 0.0),
}
# Optional keys whose default is derived from other values (-1.0 above): key -> meaning.
_DERIVED = {
    "roll_share_front": "Lr / L, the static split eq. 16 uses",
    "load_height": "cg_height",
}
_WHEEL: dict[str, tuple[str, float, float, str, Any]] = {
    "inertia": ("wheels", 0.05, 50.0, "kg m^2", None),
    "rolling_radius": ("wheels", 0.1, 1.5, "m", None),
    "loaded_radius": ("wheels", 0.1, 1.5, "m", "rolling_radius"),
    "sigma_x": ("tire", 0.005, 5.0, "m", None),
    "sigma_y": ("tire", 0.005, 5.0, "m", None),
    "c1": ("tire", 0.05, 3.0, "-", None),
    "c2": ("tire", 0.5, 500.0, "-", None),
    "c3": ("tire", 0.0, 2.0, "-", None),
    "ext_sigma_x": ("observer", 0.005, 5.0, "m", "sigma_x"),
}


@dataclass(frozen=True)
class VehicleParams:
    """Validated parameters of one vehicle (SI units; per-wheel tuples are FL, FR, RL, RR)."""

    name: str
    source: str
    mass: float
    izz: float
    lf: float
    lr: float
    half_track_front: float
    half_track_rear: float
    cg_height: float
    steering_ratio: float
    rear_toe_in: float
    gravity: float
    drag_area: float
    air_density: float
    rolling_resistance: float
    g_max: float
    theta: float
    integrator: str
    low_speed: float
    slip_speed_min: float
    conv_tol: float
    conv_time: float
    ext_gain_yaw: float
    ext_gain_vy: float
    ext_gain_fy: float
    ext_gain_yaw_vy: float
    load_tau: float
    roll_share_front: float
    load_height: float
    roll_gradient: float
    pitch_gradient: float
    ext_gain_fx: float
    ax_offset_tau: float
    ext_gain_vx: float
    inertia: tuple[float, float, float, float]
    rolling_radius: tuple[float, float, float, float]
    loaded_radius: tuple[float, float, float, float]
    sigma_x: tuple[float, float, float, float]
    sigma_y: tuple[float, float, float, float]
    c1: tuple[float, float, float, float]
    c2: tuple[float, float, float, float]
    c3: tuple[float, float, float, float]
    ext_sigma_x: tuple[float, float, float, float]
    estimator: tuple[float, ...] = ()  # the ekf mode's block (ekf_params), () = no section

    @property
    def has_estimator(self) -> bool:
        """True when the file has an ``[estimator]`` section (the ekf mode can run)."""
        return bool(self.estimator) and self.estimator[0] == 1.0

    @property
    def wheelbase(self) -> float:
        """L = Lf + Lr [m]."""
        return self.lf + self.lr

    def to_array(self) -> np.ndarray:
        """The float64 parameter array of the kernels (slots ``P_*``)."""
        p = np.zeros(N_P_ALL, dtype=np.float64)
        if self.estimator:
            p[P_K0:P_K_END] = self.estimator
        else:
            p[P_K0:P_K_END] = parse_estimator(None, self.name)
        p[P_M] = self.mass
        p[P_IZZ] = self.izz
        p[P_LF] = self.lf
        p[P_LR] = self.lr
        p[P_EF] = self.half_track_front
        p[P_ER] = self.half_track_rear
        p[P_H] = self.cg_height
        p[P_G] = self.gravity
        p[P_STEER_RATIO] = self.steering_ratio
        p[P_REAR_TOE] = self.rear_toe_in
        p[P_DRAG] = 0.5 * self.air_density * self.drag_area
        p[P_F_RR] = self.rolling_resistance
        p[P_THETA] = self.theta
        p[P_INTEGRATOR] = INTEGRATORS[self.integrator]
        p[P_V_LOW] = self.low_speed
        p[P_V_MIN] = self.slip_speed_min
        p[P_G_MAX] = self.g_max
        p[P_CONV_TOL] = self.conv_tol
        p[P_CONV_TIME] = self.conv_time
        p[P_EXT_K_R] = self.ext_gain_yaw
        p[P_EXT_K_VY] = self.ext_gain_vy
        p[P_EXT_K_FY] = self.ext_gain_fy
        p[P_EXT_K_RVY] = self.ext_gain_yaw_vy
        p[P_LOAD_TAU] = self.load_tau
        # Default roll-stiffness share: the static weight split the paper's eq. 16 uses.
        share = self.roll_share_front
        p[P_ROLL_SHARE_F] = share if share >= 0.0 else self.lr / self.wheelbase
        # Extended mode's lateral load-transfer height: a soft roll adds M g h phi to the roll
        # moment, so the effective height exceeds the CG height (h / (1 - M g h / K_phi)).
        p[P_EXT_H] = self.load_height if self.load_height > 0.0 else self.cg_height
        p[P_ROLL_GRAD] = self.roll_gradient
        p[P_PITCH_GRAD] = self.pitch_gradient
        p[P_EXT_K_FX] = self.ext_gain_fx
        p[P_EXT_AX_TAU] = self.ax_offset_tau
        p[P_EXT_K_VX] = self.ext_gain_vx
        for base, vals in (
            (P_IW, self.inertia),
            (P_RR, self.rolling_radius),
            (P_RL, self.loaded_radius),
            (P_SIGX, self.sigma_x),
            (P_SIGY, self.sigma_y),
            (P_C1, self.c1),
            (P_C2, self.c2),
            (P_C3, self.c3),
            (P_EXT_SIGX, self.ext_sigma_x),
        ):
            p[base : base + 4] = vals
        for k in range(4):
            c1, c2, c3 = self.c1[k], self.c2[k], self.c3[k]
            # d mu / d g = c1 c2 exp(-c2 g) - c3 = 0 -> g_peak; no peak (c3 = 0): never flagged.
            p[P_GPEAK + k] = math.log(c1 * c2 / c3) / c2 if c3 > 0 and c1 * c2 > c3 else 1e9
        return p


def available_params() -> list[str]:
    """Names of the shipped parameter files (``ecu/observer/params/*.toml``)."""
    return sorted(f.stem for f in PARAMS_DIR.glob("*.toml"))


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text or "\\" in text:
        path = Path(text)
    else:
        path = PARAMS_DIR / f"{text}.toml"
    if not path.is_file():
        raise ConfigError(
            f"vehicle parameter file {path} does not exist; "
            f"use a path or one of: {', '.join(available_params())}."
        )
    return path


def _get(fname: str, doc: dict[str, Any], section: str, key: str) -> Any:
    sec = doc.get(section, {})
    if not isinstance(sec, dict):
        raise ConfigError(f"{fname}: '{section}' must be a table ([{section}]).")
    return sec.get(key)


def params_from_dict(doc: dict[str, Any], fname: str = "<dict>") -> VehicleParams:
    """Validate a parsed TOML document (sections vehicle, wheels, tire, observer)."""
    known = {"name", "source", "vehicle", "wheels", "tire", "observer", "estimator"}
    for key in doc:
        if key not in known:
            raise ConfigError(
                f"{fname}: unknown top-level key '{key}'; expected one of {sorted(known)}."
            )
    out: dict[str, Any] = {
        "name": str(doc.get("name", Path(fname).stem)),
        "source": str(doc.get("source", "")),
    }
    allowed: dict[str, set[str]] = {"vehicle": set(), "wheels": set(), "tire": set()}
    allowed["observer"] = {"integrator"}
    for key, (sec, _t, lo, hi, unit, default) in _SCALARS.items():
        allowed[sec].add(key)
        val = _get(fname, doc, sec, key)
        if val is None:
            if default is None:
                raise ConfigError(
                    f"{fname}: missing key '{key}' in [{sec}] (a number in [{lo}, {hi}] {unit})."
                )
            val = default
            if key in _DERIVED:
                out[key] = -1.0  # derived in to_array()
                continue
        out[key] = number(fname, f"{sec}.{key}", val, lo, hi, unit)
    for key, (sec, lo, hi, unit, default) in _WHEEL.items():
        allowed[sec].add(key)
        val = _get(fname, doc, sec, key)
        if val is None:
            if default is None:
                raise ConfigError(
                    f"{fname}: missing key '{key}' in [{sec}] "
                    f"(a number in [{lo}, {hi}] {unit}, per axle or per wheel)."
                )
            out[key] = out[default]
            continue
        out[key] = per_wheel(fname, f"{sec}.{key}", val, lo, hi, unit)
    integ = _get(fname, doc, "observer", "integrator")
    integ = "euler" if integ is None else integ
    if integ not in INTEGRATORS:
        raise ConfigError(
            f"{fname}: key 'observer.integrator' = {integ!r} must be one of {sorted(INTEGRATORS)}."
        )
    out["integrator"] = integ
    for sec, keys in allowed.items():
        for key in doc.get(sec, {}):
            if key not in keys:
                raise ConfigError(
                    f"{fname}: unknown key '{key}' in [{sec}]; expected one of {sorted(keys)}."
                )
    for k in range(4):
        c1, c2, c3 = out["c1"][k], out["c2"][k], out["c3"][k]
        if c1 * c2 <= c3:
            raise ConfigError(
                f"{fname}: Burckhardt coefficients give no rising branch (c1*c2 = {c1 * c2:g} "
                f"must exceed c3 = {c3:g})."
            )
    out["estimator"] = tuple(float(v) for v in parse_estimator(doc.get("estimator"), fname))
    names = {f.name for f in fields(VehicleParams)}
    assert names == set(out), names ^ set(out)
    return VehicleParams(**out)


def load_params(name_or_path: str | Path) -> VehicleParams:
    """Load and validate a vehicle parameter file by name (shipped) or path."""
    path = _resolve(name_or_path)
    try:
        doc = read_toml_file(path)  # not UTF-8, binary: a TOMLDecodeError too
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc}).") from None
    return params_from_dict(doc, str(path))
