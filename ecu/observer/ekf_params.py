"""Parameters of the ekf mode: the ``[estimator]`` section of a vehicle file, validated, flattened.

The section is written by ``vecu identify`` (from runs with truth) and read here; it is optional
(a file without it runs the paper and extended modes; the ekf mode then refuses to start with one
sentence). Its values live in the same parameter array as the rest (``P_K_*`` slots, appended
after ``ecu.observer.params.N_P``): one ``ecu.blocks`` table, ``EKF_PARAM_BLOCK``, whose
suspension, tire, noise and learning entries are nested tables made from the key tables below
(``SUSP_BLOCK``, ``TIRE_BLOCK``, ...), so each coefficient's slot follows from its key
(``P_KT_*``, ``P_KS_*``, ``noise_slot``). Tables (units in brackets):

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
                             ``TIRE_KEYS``), nominal_load [N]; camber_heave_front, _rear [-]
                             (optional, 0 if absent: ``CAMBER_HEAVE_KEYS``)
    [estimator.noise]        optional: measurement and process noise (defaults tuned on the
                             training set, ``NOISE`` below)
    [estimator.learning]     optional: when offsets are learnt (``LEARNING`` below)
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from vecu.common.checks import number
from vecu.common.errors import ConfigError
from vecu.ecu.blocks import Block

N_LOAD = 11  # load-model coefficients per wheel
N_LOAD_OLD = 9  # the load model without the heave terms (files written before them)
# The [estimator] keys: (key, low, high, meaning [unit]) or (key, default, low, high, meaning)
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
# optional keys of [estimator.tire] (0 if absent): the camber the suspension's travel gives a
# wheel (CommonRoad's multi-body model: camber = roll + D z_S + E z_S^2 per corner, D and E of
# opposite sign left and right), in the load model's terms. In pitch and heave both wheels of an
# axle travel alike, so their camber thrusts are equal and opposite: no sensor sees them, and
# the tire model has to say them. Measured, vehicle 1's hard straight braking: FL +313 N, FR
# -247 N at zero slip angle; the axle's mean load change explains 2/3 of that RMS. The right
# wheel's force is the left one's, negated.
CAMBER_HEAVE_KEYS = (
    ("camber_heave_front", -2.0, 2.0, "FL's Fy per N of the front axle's load change [-]", 0.0),
    ("camber_heave_rear", -2.0, 2.0, "RL's Fy per N of the rear axle's load change [-]", 0.0),
)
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


def _entries(spec: tuple[tuple[Any, ...], ...]) -> list[tuple[str, int, str, str]]:
    """Block entries (key, 1, unit, meaning) of a key table (its meanings end in [unit])."""
    out = []
    for key, *rest in spec:
        what = [v for v in rest if isinstance(v, str)][-1]
        m = re.search(r"\s*\[([^\]]*)\]\s*$", what)
        unit = m.group(1) if m else "-"
        out.append((key, 1, unit, what[: m.start()] if m else what))
    return out


# ---- slots of the block, from P_K0 on (offsets computed: ``ecu.blocks``) ----------------------
P_K0 = 71  # first slot of the block (= ecu.observer.params.N_P; checked there)
EKF_PARAM_BLOCK = _k = Block("p[P_K0:]: the ekf mode's parameters ([estimator])", start=P_K0)
P_K_PRESENT = _k.add("P_K_PRESENT", 1, "-", "1.0 when the file has an [estimator] section")
P_K_BBAL = _k.add("P_K_BBAL", 1, "-", "brake_balance_front: front share of the brake torque")
P_K_DSPLIT = _k.add("P_K_DSPLIT", 1, "-", "drive_share_front: front share of the drive torque")
P_K_AGE = _k.add("P_K_AGE", 1, "s", "abs_age: age of an ABS wheel speed at its frame's instant")
P_K_GRAV = _k.add("P_K_GRAV", 1, "-", "imu_gravity: 1 when the accelerometers read tilt's gravity")
SUSP_BLOCK = _k.table("P_K_SUSP", _entries(_SUSP + _HEAVE), "[estimator.suspension]")
P_K_SUSP = SUSP_BLOCK.start
P_K_LOADS = _k.add("P_K_LOADS", 4 * N_LOAD, "N, N/(m/s^2)..", "c0..c10 of FL, FR, RL, RR in turn")
TIRE_BLOCK = _k.table("P_K_TIRE", _entries(TIRE_KEYS), "[estimator.tire]")
P_K_TIRE = TIRE_BLOCK.start
NOISE_BLOCK = _k.table("P_K_NOISE", _entries(NOISE), "[estimator.noise]")
P_K_NOISE = NOISE_BLOCK.start
LEARN_BLOCK = _k.table("P_K_LEARN", _entries(LEARNING), "[estimator.learning]")
P_K_LEARN = LEARN_BLOCK.start
P_K_RRA = _k.add("P_K_RRA", 1, "m", "rolling_resistance_arm f_rr R (optional key)")
P_KT_CAMBER_HEAVE = _k.add(
    "P_KT_CAMBER_HEAVE", 2, "-", "camber_heave_front, _rear (optional [estimator.tire] keys)"
)
P_K_END = _k.close(globals())
N_TIRE = TIRE_BLOCK.size
_TOP_SLOT = {"brake_balance_front": P_K_BBAL, "drive_share_front": P_K_DSPLIT, "abs_age": P_K_AGE}

# the single coefficients the kernels read, by their key (a key that is not in its table
# fails here, at import)
P_KS_ROLL_W = SUSP_BLOCK.offset("roll_frequency")  # [rad/s]
P_KS_ROLL_Z = SUSP_BLOCK.offset("roll_damping")  # [-]
P_KS_ROLL_GRAD = SUSP_BLOCK.offset("roll_gradient")  # [rad per m/s^2]
P_KS_PITCH_W = SUSP_BLOCK.offset("pitch_frequency")  # [rad/s]
P_KS_PITCH_Z = SUSP_BLOCK.offset("pitch_damping")  # [-]
P_KS_PITCH_GRAD = SUSP_BLOCK.offset("pitch_gradient")  # [rad per m/s^2]
P_KS_HEAVE_W = SUSP_BLOCK.offset("heave_frequency")  # [rad/s]
P_KS_HEAVE_Z = SUSP_BLOCK.offset("heave_damping")  # [-]
P_KT_PEAK_X = TIRE_BLOCK.offset("peak_x")
P_KT_SHAPE_X = TIRE_BLOCK.offset("shape_x")
P_KT_STIFF_X = TIRE_BLOCK.offset("stiffness_x")
P_KT_CURV_X = TIRE_BLOCK.offset("curvature_x")
P_KT_PEAK_Y = TIRE_BLOCK.offset("peak_y")
P_KT_SHAPE_Y = TIRE_BLOCK.offset("shape_y")
P_KT_STIFF_Y = TIRE_BLOCK.offset("stiffness_y")
P_KT_CURV_Y = TIRE_BLOCK.offset("curvature_y")
P_KT_COMB_BX = TIRE_BLOCK.offset("comb_bx")
P_KT_COMB_CX = TIRE_BLOCK.offset("comb_cx")
P_KT_COMB_BY = TIRE_BLOCK.offset("comb_by")
P_KT_COMB_CY = TIRE_BLOCK.offset("comb_cy")
P_KT_LOAD_PEAK_X = TIRE_BLOCK.offset("load_peak_x")
P_KT_LOAD_PEAK_Y = TIRE_BLOCK.offset("load_peak_y")
P_KT_LOAD_STIFF_Y = TIRE_BLOCK.offset("load_stiffness_y")
P_KT_CAMBER_ROLL = TIRE_BLOCK.offset("camber_roll")
P_KT_NOMINAL_LOAD = TIRE_BLOCK.offset("nominal_load")
P_K_TAU_T = NOISE_BLOCK.offset("torque_rate_tau")  # [s] decay time of a torque rate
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

    for spec, block in ((NOISE, NOISE_BLOCK), (LEARNING, LEARN_BLOCK)):
        for key, default, *_ in spec:
            put(block.offset(key), default)
    if doc is None:
        return out
    if not isinstance(doc, dict):
        raise ConfigError(f"{fname}: 'estimator' must be a table ([estimator]).")
    tables = {"suspension", "loads", "tire", "noise", "learning"}
    top = {k for k, *_ in _TOP} | {"imu_gravity", "source", _RRA[0]} | tables
    _no_unknown(fname, "estimator", doc, top)
    put(P_K_PRESENT, 1.0)
    for key, lo, hi, what in _TOP:
        if key not in doc:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator] ({what}).")
        put(_TOP_SLOT[key], number(fname, f"estimator.{key}", doc[key], lo, hi, what))
    key, lo, hi, what, default = _RRA
    put(P_K_RRA, number(fname, f"estimator.{key}", doc.get(key, default), lo, hi, what))
    grav = doc.get("imu_gravity", True)
    if not isinstance(grav, bool):
        raise ConfigError(f"{fname}: key 'estimator.imu_gravity' must be true or false.")
    put(P_K_GRAV, 1.0 if grav else 0.0)
    susp = _table(fname, doc, "suspension", True)
    _no_unknown(fname, "estimator.suspension", susp, {k for k, *_ in _SUSP + _HEAVE})
    for key, lo, hi, what in _SUSP:
        if key not in susp:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator.suspension] ({what}).")
        v = number(fname, f"estimator.suspension.{key}", susp[key], lo, hi, what)
        put(SUSP_BLOCK.offset(key), v)
    for key, lo, hi, what, default in _HEAVE:
        v = number(fname, f"estimator.suspension.{key}", susp.get(key, default), lo, hi, what)
        put(SUSP_BLOCK.offset(key), v)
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
    _no_unknown(fname, "estimator.tire", tire, {k for k, *_ in TIRE_KEYS + CAMBER_HEAVE_KEYS})
    for key, lo, hi, what in TIRE_KEYS:
        if key not in tire:
            raise ConfigError(f"{fname}: missing key '{key}' in [estimator.tire] ({what}).")
        put(TIRE_BLOCK.offset(key), number(fname, f"estimator.tire.{key}", tire[key], lo, hi, what))
    for j, (key, lo, hi, what, default) in enumerate(CAMBER_HEAVE_KEYS):
        v = number(fname, f"estimator.tire.{key}", tire.get(key, default), lo, hi, what)
        put(P_KT_CAMBER_HEAVE + j, v)
    for name, spec, block in (("noise", NOISE, NOISE_BLOCK), ("learning", LEARNING, LEARN_BLOCK)):
        sec = _table(fname, doc, name, False)
        _no_unknown(fname, f"estimator.{name}", sec, {k for k, *_ in spec})
        for key, _default, lo, hi, what in spec:
            if key in sec:
                v = number(fname, f"estimator.{name}.{key}", sec[key], lo, hi, what)
                put(block.offset(key), v)
    return out


def noise_slot(key: str) -> int:
    """Parameter slot of a ``[estimator.noise]`` key (for overrides in tools and tests)."""
    return NOISE_BLOCK.offset(key)


def learning_slot(key: str) -> int:
    """Parameter slot of a ``[estimator.learning]`` key."""
    return LEARN_BLOCK.offset(key)
