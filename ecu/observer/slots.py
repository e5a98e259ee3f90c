"""Named slots (with units) of the observer's state ``x``, measured input ``u`` and outputs ``y``.

All three are flat float64 arrays preallocated by the caller (``new_state``, ``new_input``,
``new_output``). Per-wheel quantities are 4 consecutive slots in the order FL, FR, RL, RR
(``WHEELS``): ``x[FX + k]`` is wheel ``k``. Frame: ISO 8855 (x forward, y left, z up, yaw and
steering positive to the left), SI units.

State x (paper eq. 18: x = (x1, X), x1 = wheel speeds, X = (Vx, Vy, r, Fx_ij, Fy_ij)):
    W      4  [rad/s]  wheel-speed estimates w^_ij (x1)
    VX        [m/s]    longitudinal speed of the CG, body frame
    VY        [m/s]    lateral speed of the CG, body frame, left positive
    R         [rad/s]  yaw rate (psi dot)
    PSI       [rad]    yaw angle, psi^ = integral of r^ (erratum 8, open loop, unwrapped)
    FX     4  [N]      longitudinal tire forces, wheel frame
    FY     4  [N]      lateral tire forces, wheel frame
    T      4  [N m]    unknown-input estimates T^_ij (paper eq. 21); in the open-loop model the
                       known torques are copied here
    AXF, AYF  [m/s^2]  low-passed measured accelerations (extended mode's dynamic load transfer)
    BAX       [m/s^2]  extended mode: slow offset of the tilt-compensated ax against the tire
                       model's force balance (sensor bias, gravity-model error), removed from ax
    CONV_T    [s]      time the filtered innovation has stayed below the convergence tolerance
    INNOV_F   [rad/s]  low-passed max_ij |w_ij - w^_ij|
    WORK..    scratch of the integrator (not state; keeps the step allocation-free)
    X_EKF..   the ekf mode's own block (``ecu.observer.ekf_slots``); the ekf mode copies its
              estimates into W, VX, VY, R, PSI, FX, FY, T above after every cycle, so that
              every mode publishes from the same slots

Measured input u (paper eq. 20, plus the wheel speeds y = x1 of eq. 19 and the yaw rate that
only the extended mode uses):
    OMEGA  4  [rad/s]  measured wheel speeds
    DELTA  4  [rad]    road-wheel steering angles (rear: toe)
    AX, AY    [m/s^2]  measured accelerations (used by eq. 16 for the loads)
    YAW_RATE  [rad/s]  measured yaw rate (extended mode only)

Output y (derived each step, overwritten):
    FZ     4  [N]      vertical loads (eq. 16, corrected; Fz >= 0)
    SIDESLIP  [rad]    beta = atan2(Vy, Vx) (eq. 6 with atan2)
    AX_MODEL, AY_MODEL [m/s^2]  kinematic accelerations from the force balance (eq. 1):
                       ax = sum(Fx cos d - Fy sin d)/M - F_drag/M, ay = sum(Fx sin d + Fy cos d)/M
    YAW_ACC   [rad/s^2] r dot from eq. 1 (erratum 1)
    SLIP_L 4  [-]      longitudinal slip g_l (eq. 4 with erratum 5), guarded denominator
    SLIP_ANGLE 4 [rad] wheel slip angle beta_ij (eq. 9, exact atan2 form, erratum 6)
    SLIP   4  [-]      resultant slip g (eq. 12)
    MU     4  [-]      friction coefficient mu(g) (eq. 13)
    QUALITY 4 [-]      0 OK, 1 past the friction peak, 2 torque not observable (frozen, low speed)
    CONVERGED [-]      1.0 once the filtered innovation stayed small for ``conv_time``
    INNOV     [rad/s]  max_ij |w_ij - w^_ij| of this step
    V_LON  4  [m/s]    wheel-frame longitudinal speed of each wheel centre (erratum 5)
    SD_*      standard deviations of VX, VY, R, FX, FY, T from the ekf mode's covariance
    OFS_*     the ekf mode's learnt offsets (gyro, ay, ax) and whether they were learnt
    GATED  4  [-]      ekf mode: 1 when wheel k's speed failed the innovation gate
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.blocks import Block

WHEELS = ("FL", "FR", "RL", "RR")
N_WHEELS = 4

# ---- state x (``ecu.blocks`` tables: offsets computed) --------------------------------------
STATE_BLOCK = _x = Block("x: observer state")
_x.section("integrated by the ODE solver (paper and extended modes)")
W = _x.add("W", 4, "rad/s", "wheel-speed estimates")
VX = _x.add("VX", 1, "m/s", "longitudinal speed of the CG, body frame")
VY = _x.add("VY", 1, "m/s", "lateral speed of the CG, body frame, left positive")
R = _x.add("R", 1, "rad/s", "yaw rate")
PSI = _x.add("PSI", 1, "rad", "yaw angle (integral of r)")
FX = _x.add("FX", 4, "N", "longitudinal forces, wheel frame")
FY = _x.add("FY", 4, "N", "lateral forces, wheel frame")
T = _x.add("T", 4, "N m", "torque estimates (unknown input)")
AXF = _x.add("AXF", 1, "m/s^2", "low-passed measured ax (extended mode)")
AYF = _x.add("AYF", 1, "m/s^2", "low-passed measured ay (extended mode)")
BAX = _x.add("BAX", 1, "m/s^2", "offset of the compensated ax against the tire model (extended)")
N_ODE = _x.end  # slots 0..N_ODE-1 are integrated by the ODE solver
_x.section("persistent, not integrated")
CONV_T = _x.add("CONV_T", 1, "s", "time the innovation has been small")
INNOV_F = _x.add("INNOV_F", 1, "rad/s", "low-passed innovation")
N_STATE = _x.end  # the persistent state ends here
# Integrator scratch (RK4 needs x0, an accumulator, a stage state and one derivative).
_x.section("integrator scratch")
WORK_X0 = _x.add("WORK_X0", N_ODE, "SI", "RK4: the step's start")
WORK_ACC = _x.add("WORK_ACC", N_ODE, "SI", "RK4: accumulator")
WORK_STAGE = _x.add("WORK_STAGE", N_ODE, "SI", "RK4: stage state")
WORK_DX = _x.add("WORK_DX", N_ODE, "SI", "RK4: one derivative")
N_X_UIO = _x.end  # paper and extended modes use x[0:N_X_UIO]
# The ekf mode's block (its own state vector, covariance and scratch; ``ekf_slots``): after
# the UIO's slots, so that the paper mode's layout is unchanged. Sizes: NK states, NK x NK
# covariance, two NK x NK work matrices, six NK vectors, N_AUX auxiliaries (``ekf_slots``'
# tables must fit them: NK exactly, the auxiliaries at most N_AUX).
NK = 26
N_AUX = 47
_x.section("the ekf mode (vecu.ecu.observer.ekf_slots)")
X_EKF = _x.add("X_EKF", NK + 3 * NK * NK + 6 * NK + N_AUX, "SI", "EKF_X_BLOCK")
# The ECU's integrity monitor (``ecu.runtime.integrity``) keeps its filters after the ekf block:
# they are per-sensor states of the ECU, saved and reset with the observer's (the table:
# ``ecu.runtime.integrity_slots``, at most N_INTEG).
N_INTEG = 192
_x.section("the integrity monitor (vecu.ecu.runtime.integrity_slots)")
X_INTEG = _x.add("X_INTEG", N_INTEG, "SI", "INTEG_BLOCK")
N_X = _x.close(globals())

# ---- measured input u ----------------------------------------------------------------------
INPUT_BLOCK = _u = Block("u: measured input")
OMEGA = _u.add("OMEGA", 4, "rad/s", "measured wheel speeds")
DELTA = _u.add("DELTA", 4, "rad", "road-wheel angles (rear: toe)")
AX = _u.add("AX", 1, "m/s^2", "measured longitudinal acceleration")
AY = _u.add("AY", 1, "m/s^2", "measured lateral acceleration")
YAW_RATE = _u.add("YAW_RATE", 1, "rad/s", "measured yaw rate")
N_U = _u.close(globals())

# ---- outputs y -----------------------------------------------------------------------------
OUTPUT_BLOCK = _y = Block("y: outputs")
FZ = _y.add("FZ", 4, "N", "vertical loads")
SIDESLIP = _y.add("SIDESLIP", 1, "rad", "beta = atan2(Vy, Vx)")
AX_MODEL = _y.add("AX_MODEL", 1, "m/s^2", "kinematic, from the force balance")
AY_MODEL = _y.add("AY_MODEL", 1, "m/s^2", "kinematic, from the force balance")
YAW_ACC = _y.add("YAW_ACC", 1, "rad/s^2", "r dot from eq. 1")
SLIP_L = _y.add("SLIP_L", 4, "-", "longitudinal slips")
SLIP_ANGLE = _y.add("SLIP_ANGLE", 4, "rad", "wheel slip angles")
SLIP = _y.add("SLIP", 4, "-", "resultant slips")
MU = _y.add("MU", 4, "-", "friction coefficients")
QUALITY = _y.add("QUALITY", 4, "-", "quality codes Q_*")
CONVERGED = _y.add("CONVERGED", 1, "-", "0/1")
INNOV = _y.add("INNOV", 1, "rad/s", "max_ij |w_ij - w^_ij| of this step")
V_LON = _y.add("V_LON", 4, "m/s", "wheel-frame longitudinal speeds")
# ekf mode only (NaN in the other modes): standard deviations from the covariance, the
# learnt sensor offsets and the measurements its innovation gate rejected this cycle
_y.section("ekf mode only (NaN in the other modes)")
SD_VX = _y.add("SD_VX", 1, "m/s", "standard deviation of VX")
SD_VY = _y.add("SD_VY", 1, "m/s", "of VY")
SD_R = _y.add("SD_R", 1, "rad/s", "of R")
SD_FX = _y.add("SD_FX", 4, "N", "of FX")
SD_FY = _y.add("SD_FY", 4, "N", "of FY")
SD_T = _y.add("SD_T", 4, "N m", "of T")
# the stated 1-sigma: sqrt(P) calibrated against the errors (ecu.observer.sigma), what a
# consumer may read as the estimate's standard error
SIGMA_VX = _y.add("SIGMA_VX", 1, "m/s", "stated 1-sigma of VX")
SIGMA_VY = _y.add("SIGMA_VY", 1, "m/s", "of VY")
SIGMA_R = _y.add("SIGMA_R", 1, "rad/s", "of R")
SIGMA_FX = _y.add("SIGMA_FX", 4, "N", "of FX")
SIGMA_FY = _y.add("SIGMA_FY", 4, "N", "of FY")
SIGMA_T = _y.add("SIGMA_T", 4, "N m", "of T")
OFS_YAW_RATE = _y.add("OFS_YAW_RATE", 1, "rad/s", "gyro offset")
OFS_AY = _y.add("OFS_AY", 1, "m/s^2", "lateral accelerometer offset")
OFS_AX = _y.add("OFS_AX", 1, "m/s^2", "longitudinal accelerometer offset (and road grade)")
OFS_LEARNT = _y.add("OFS_LEARNT", 1, "-", "1 once the offsets were learnt straight and steady")
GATED = _y.add("GATED", 4, "-", "1 when wheel k's speed failed the innovation gate this cycle")
N_Y = _y.close(globals())

# Quality codes (y[QUALITY + k])
Q_OK = 0
Q_PAST_PEAK = 1
Q_NOT_OBSERVABLE = 2

# Observer modes (the ECU_STATUS frame's OBSERVER_MODE)
MODE_PAPER = 0
MODE_EXTENDED = 1
MODE_EKF = 2
MODE_NAMES = ("paper", "extended", "ekf")

STATE_NAMES = (
    [f"w_{w}" for w in WHEELS]
    + ["vx", "vy", "yaw_rate", "yaw"]
    + [f"fx_{w}" for w in WHEELS]
    + [f"fy_{w}" for w in WHEELS]
    + [f"torque_{w}" for w in WHEELS]
    + ["axf", "ayf", "bax", "conv_t", "innov_f"]
)
assert len(STATE_NAMES) == N_STATE


def new_state() -> np.ndarray:
    """A zeroed state vector (float64, ``N_X`` slots including the integrator scratch)."""
    return np.zeros(N_X, dtype=np.float64)


def new_input() -> np.ndarray:
    """A zeroed measured-input vector (float64, ``N_U`` slots)."""
    return np.zeros(N_U, dtype=np.float64)


def new_output() -> np.ndarray:
    """A zeroed output vector (float64, ``N_Y`` slots)."""
    return np.zeros(N_Y, dtype=np.float64)
