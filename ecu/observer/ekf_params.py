"""Parameters of the ekf mode: the ``[estimator]`` section of a vehicle file, validated, flattened.

The section is written by ``vecu identify`` (from runs with truth) and read here; it is optional
(a file without it runs the paper and extended modes; the ekf mode then refuses to start with one
sentence). Its values live in the same parameter array as the rest (``P_K_*`` slots, appended
after ``ecu.observer.params.N_P``). Tables (units in brackets):

    [estimator]              brake_balance_front [-], drive_share_front [-], abs_age [s],
                             imu_gravity (bool: the accelerometers read gravity of roll/pitch),
                             rolling_resistance_arm [m] (optional, 0 if absent: f_rr R, the
                             wheel torque per newton of load that rolling resistance takes)
    [estimator.suspension]   roll_frequency [rad/s], roll_damping [-], roll_gradient
                             [rad per m/s^2], pitch_frequency, pitch_damping, pitch_gradient;
                             heave_frequency [rad/s], heave_damping [-] (optional: files of
                             the 9-coefficient load model have none)
    [estimator.loads]        FL, FR, RL, RR: 11 coefficients each of the load model
                             Fz = c0 + c1 ax + c2 axf + c3 ay + c4 ayf + c5 axf'/w_p + c6 ayf'/w_r
                                  + c7 ayf |ayf| + c8 axf ayf + c9 h + c10 h'/w_h
                                                                     [N, N per m/s^2, ...]
                             (axf, ayf: the accelerations through the pitch and roll filters;
                             h: ay^2 through the heave filter); 9 are read as c9 = c10 = 0
    [estimator.tire]         the tire model of ``ecu.observer.ekf_model.tire_forces`` (keys in
                             ``TIRE_KEYS``), nominal_load [N]
    [estimator.noise]        optional: measurement and process noise (defaults tuned on the
                             training set, ``NOISE`` below)
    [estimator.learning]     optional: when offsets are learnt (``LEARNING`` below)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from common.checks import number
from common.errors import ConfigError

P_K0 = 71  # first slot of the block (= ecu.observer.params.N_P; checked there)
P_K_PRESENT = P_K0  # 1.0 when the file has an [estimator] section
P_K_BBAL = P_K0 + 1  # [-] front share of the brake torque
P_K_DSPLIT = P_K0 + 2  # [-] front share of the drive torque
P_K_AGE = P_K0 + 3  # [s] age of an ABS wheel speed at its frame's instant
P_K_GRAV = P_K0 + 4  # [-] 1: accelerometers read gravity of body roll and pitch
P_K_SUSP = P_K0 + 5  # 8: roll w, zeta, gradient; pitch w, zeta, gradient; heave w, zeta
N_LOAD = 11  # load-model coefficients per wheel
N_LOAD_OLD = 9  # the load model without the heave terms (files written before them)
P_K_LOADS = P_K_SUSP + 8  # 4 x N_LOAD load-model coefficients
P_K_TIRE = P_K_LOADS + 4 * N_LOAD  # N_TIRE tire coefficients
TIRE_KEYS = (
    # key, low, high, meaning
    ("peak_x", 0.2, 3.0, "longitudinal friction peak D_x [-]"),
    ("shape_x", 1.0, 2.0, "shape factor C_x [-]"),
    ("stiffness_x", 2.0, 100.0, "longitudinal slip stiffness per load K_x [1/unit slip]"),
    ("curvature_x", -3.0, 1.0, "curvature E_x [-]"),
    ("peak_y", 0.2, 3.0, "lateral friction peak D_y [-]"),
    ("shape_y", 1.0, 2.0, "shape factor C_y [-]"),
    ("stiffness_y", 2.0, 100.0, "cornering stiffness per load K_y [1/rad]"),
    ("curvature_y", -3.0, 1.0, "curvature E_y [-]"),
    ("comb_bx", 0.0, 50.0, "combined slip: Fx weighting B by slip angle [-]"),
    ("comb_cx", 0.0, 3.0, "combined slip: Fx weighting C [-]"),
    ("comb_by", 0.0, 50.0, "combined slip: Fy weighting B by longitudinal slip [-]"),
    ("comb_cy", 0.0, 3.0, "combined slip: Fy weighting C [-]"),
    ("load_peak_x", -0.9, 0.9, "peak_x change per unit of relative load change [-]"),
    ("load_peak_y", -0.9, 0.9, "peak_y change per unit of relative load change [-]"),
    ("load_stiffness_y", -0.9, 0.9, "stiffness_y change per unit of relative load change [-]"),
    ("camber_roll", -10.0, 10.0, "lateral force per load per rad of body roll (camber) [1/rad]"),
    ("nominal_load", 100.0, 50000.0, "load of the nominal coefficients [N]"),
)
N_TIRE = len(TIRE_KEYS)
P_K_NOISE = P_K_TIRE + N_TIRE
NOISE = (
    # key, default, low, high, meaning
    ("abs_sigma", 0.2, 1e-3, 10.0, "ABS wheel-speed noise [rad/s]"),
    ("gyro_sigma", 0.002, 1e-5, 1.0, "gyro noise [rad/s]"),
    ("ax_sigma", 0.1, 1e-3, 5.0, "ax noise and model error [m/s^2]"),
    ("ay_sigma", 0.1, 1e-3, 5.0, "ay noise and model error [m/s^2]"),
    ("tire_x_abs", 100.0, 1.0, 1e4, "tire model error, Fx, absolute part [N]"),
    ("tire_x_rel", 0.2, 0.0, 2.0, "tire model error, Fx, share of the force [-]"),
    ("tire_y_abs", 50.0, 1.0, 1e4, "tire model error, Fy, absolute part [N]"),
    ("tire_y_rel", 0.2, 0.0, 2.0, "tire model error, Fy, share of the force [-]"),
    ("q_wheel", 0.01, 0.0, 1e6, "wheel-speed process noise [(rad/s)^2/s]"),
    ("q_speed", 0.01, 0.0, 1e6, "Vx, Vy process noise [(m/s)^2/s]"),
    # the yaw moment the model misses: 1e-5 is about 57 N m (white, per cycle) on a 1800 kg m^2
    # car, a few tens of newtons of lateral force; 1e-3 (the old value, 570 N m) let r^ wander
    # freely, so a short straight stretch could not tell the gyro's offset from the yaw rate.
    # Training set, vehicles 1 and 2, realistic and offsets: the yaw angle better in 7 of
    # the 8 cells with a straight stretch (e.g. step_steer v2 offsets 0.20 -> 0.07 deg),
    # accel_then_brake (straight and steady only in the first cycles: the offset is hardly
    # learnt there) 0.45 -> 1.34 deg on vehicle 2, realistic
    ("q_yaw_rate", 1e-5, 0.0, 1e6, "yaw-rate process noise [(rad/s)^2/s]"),
    ("q_fx", 4e5, 0.0, 1e12, "Fx random walk, steady torque [N^2/s]"),
    ("q_fy", 4e6, 0.0, 1e12, "Fy random walk [N^2/s]"),
    ("q_torque", 1e6, 0.0, 1e12, "torque random walk in the brake and drive patterns [(N m)^2/s]"),
    ("q_torque_wheel", 0.1, 0.0, 1e12, "torque random walk of one wheel alone [(N m)^2/s]"),
    ("q_torque_rate", 1e9, 0.0, 1e15, "torque-rate random walk, patterns [(N m/s)^2/s]"),
    ("torque_rate_tau", 0.1, 0.005, 10.0, "decay time of a torque rate [s]"),
    ("q_gyro_offset", 1e-10, 0.0, 1.0, "gyro offset random walk [(rad/s)^2/s]"),
    ("q_ay_offset", 1e-8, 0.0, 1.0, "ay offset random walk [(m/s^2)^2/s]"),
    ("q_ax_offset", 1e-8, 0.0, 1.0, "ax offset random walk [(m/s^2)^2/s]"),
    ("gate", 5.0, 0.0, 100.0, "innovation gate of the wheel speeds [sigma] (0: off)"),
    ("q_fx_ramp", 2.0, 0.0, 100.0, "Fx random walk per (torque rate / R)^2 [s]"),
)
P_K_LEARN = P_K_NOISE + len(NOISE)
LEARNING = (
    ("max_road_wheel_angle", 0.003, 0.0, 0.5, "straight: |road-wheel angle| below [rad]"),
    ("max_ay", 0.5, 0.0, 10.0, "straight: |ay - offset| below [m/s^2]"),
    ("max_yaw_rate", 0.02, 0.0, 1.0, "straight: |yaw rate - offset| below [rad/s]"),
    ("max_ax", 1.0, 0.0, 10.0, "steady: |ax - offset| below [m/s^2]"),
    ("initial_gyro_offset_sigma", 0.01, 1e-6, 1.0, "prior of the gyro offset [rad/s]"),
    ("initial_ay_offset_sigma", 0.2, 1e-6, 5.0, "prior of the ay offset [m/s^2]"),
    ("initial_ax_offset_sigma", 0.2, 1e-6, 5.0, "prior of the ax offset [m/s^2]"),
    ("learnt_after", 0.5, 0.0, 60.0, "offsets count as learnt after this long straight [s]"),
)
P_K_RRA = P_K_LEARN + len(LEARNING)  # [m] rolling resistance arm f_rr R (optional key)
P_K_END = P_K_RRA + 1

_TOP = (
    ("brake_balance_front", 0.0, 1.0, "front share of the brake torque [-]"),
    ("drive_share_front", 0.0, 1.0, "front share of the drive torque [-]"),
    ("abs_age", 0.0, 0.1, "age of an ABS wheel speed at its frame's instant [s]"),
)
_SUSP = (
    ("roll_frequency", 1.0, 100.0, "[rad/s]"),
    ("roll_damping", 0.01, 3.0, "[-]"),
    ("roll_gradient", 0.0, 0.2, "[rad per m/s^2]"),
    ("pitch_frequency", 1.0, 100.0, "[rad/s]"),
    ("pitch_damping", 0.01, 3.0, "[-]"),
    ("pitch_gradient", 0.0, 0.2, "[rad per m/s^2]"),
)
# optional (files written before it have none: no rolling resistance in the torques)
_RRA = ("rolling_resistance_arm", 0.0, 0.05, "[m] f_rr R: wheel torque per load", 0.0)
# optional (the heave filter; without it the load model's heave terms are zero)
_HEAVE = (
    ("heave_frequency", 1.0, 100.0, "[rad/s]", 10.0),
    ("heave_damping", 0.01, 3.0, "[-]", 0.3),
)
WHEELS = ("FL", "FR", "RL", "RR")


def _table(fname: str, doc: dict[str, Any], name: str, required: bool) -> dict[str, Any]:
    sec = doc.get(name)
    if sec is None:
        if required:
            raise ConfigError(f"{fname}: the [estimator] section needs a [estimator.{name}] table.")
        return {}
    if not isinstance(sec, dict):
        raise ConfigError(f"{fname}: 'estimator.{name}' must be a table ([estimator.{name}]).")
    return sec


def _no_unknown(fname: str, where: str, sec: dict[str, Any], keys: set[str]) -> None:
    for key in sec:
        if key not in keys:
            raise ConfigError(
                f"{fname}: unknown key '{key}' in [{where}]; expected one of {sorted(keys)}."
            )


def parse_estimator(doc: dict[str, Any] | None, fname: str) -> np.ndarray:
    """The ``P_K0 .. P_K_END`` block from a parsed ``[estimator]`` table (zeros if absent)."""
    out = np.zeros(P_K_END - P_K0)

    def put(slot: int, v: float) -> None:
        out[slot - P_K0] = v

    for i, spec in enumerate(NOISE):
        put(P_K_NOISE + i, spec[1])
    for i, spec in enumerate(LEARNING):
        put(P_K_LEARN + i, spec[1])
    if doc is None:
        return out
    if not isinstance(doc, dict):
        raise ConfigError(f"{fname}: 'estimator' must be a table ([estimator]).")
    tables = {"suspension", "loads", "tire", "noise", "learning"}
    top = {k for k, *_ in _TOP} | {"imu_gravity", "source", _RRA[0]} | tables
    _no_unknown(fname, "estimator", doc, top)
    put(P_K_PRESENT, 1.0)
    for i, (key, lo, hi, what) in enumerate(_TOP):
        if key not in doc:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator] ({what}).")
        put(P_K_BBAL + i, number(fname, f"estimator.{key}", doc[key], lo, hi, what))
    key, lo, hi, what, default = _RRA
    put(P_K_RRA, number(fname, f"estimator.{key}", doc.get(key, default), lo, hi, what))
    grav = doc.get("imu_gravity", True)
    if not isinstance(grav, bool):
        raise ConfigError(f"{fname}: key 'estimator.imu_gravity' must be true or false.")
    put(P_K_GRAV, 1.0 if grav else 0.0)
    susp = _table(fname, doc, "suspension", True)
    _no_unknown(fname, "estimator.suspension", susp, {k for k, *_ in _SUSP + _HEAVE})
    for i, (key, lo, hi, what) in enumerate(_SUSP):
        if key not in susp:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator.suspension] ({what}).")
        put(P_K_SUSP + i, number(fname, f"estimator.suspension.{key}", susp[key], lo, hi, what))
    for i, (key, lo, hi, what, default) in enumerate(_HEAVE):
        v = number(fname, f"estimator.suspension.{key}", susp.get(key, default), lo, hi, what)
        put(P_K_SUSP + len(_SUSP) + i, v)
    loads = _table(fname, doc, "loads", True)
    _no_unknown(fname, "estimator.loads", loads, set(WHEELS))
    for k, w in enumerate(WHEELS):
        row = loads.get(w)
        if not isinstance(row, list) or len(row) not in (N_LOAD, N_LOAD_OLD):
            raise ConfigError(
                f"{fname}: key 'estimator.loads.{w}' must be a list of {N_LOAD} numbers "
                "(the load-model coefficients, see ecu/observer/ekf_params.py; 9 from an "
                "older vecu identify are read without the heave terms)."
            )
        for j, c in enumerate(row):
            put(P_K_LOADS + N_LOAD * k + j, number(fname, f"estimator.loads.{w}[{j}]", c,
                                                   -1e6, 1e6, "(load coefficient)"))  # fmt: skip
    if not out[P_K_LOADS - P_K0] + out[P_K_LOADS + N_LOAD - P_K0] > 0.0:
        raise ConfigError(f"{fname}: the static loads (estimator.loads c0) must be positive.")
    tire = _table(fname, doc, "tire", True)
    _no_unknown(fname, "estimator.tire", tire, {k for k, *_ in TIRE_KEYS})
    for i, (key, lo, hi, what) in enumerate(TIRE_KEYS):
        if key not in tire:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator.tire] ({what}).")
        put(P_K_TIRE + i, number(fname, f"estimator.tire.{key}", tire[key], lo, hi, what))
    for name, spec, base in (("noise", NOISE, P_K_NOISE), ("learning", LEARNING, P_K_LEARN)):
        sec = _table(fname, doc, name, False)
        _no_unknown(fname, f"estimator.{name}", sec, {k for k, *_ in spec})
        for i, (key, _default, lo, hi, what) in enumerate(spec):
            if key in sec:
                put(base + i, number(fname, f"estimator.{name}.{key}", sec[key], lo, hi, what))
    return out


def noise_slot(key: str) -> int:
    """Parameter slot of a ``[estimator.noise]`` key (for overrides in tools and tests)."""
    return P_K_NOISE + [k for k, *_ in NOISE].index(key)


def learning_slot(key: str) -> int:
    """Parameter slot of a ``[estimator.learning]`` key."""
    return P_K_LEARN + [k for k, *_ in LEARNING].index(key)
