"""Named slots of the ekf mode: its state vector, covariance, scratch and auxiliaries inside ``x``.

The ekf mode keeps everything in the observer's flat state array ``x`` (``slots.new_state``),
after the UIO's slots, starting at ``slots.X_EKF``. The blocks below are ``ecu.blocks`` tables
(offsets computed; ``AUX_BLOCK.layout()`` lists one); XK..XAUX are absolute indices into
``x``, K* relative to XK and A_* relative to XAUX; ``view_*`` helpers in ``ecu.observer.ekf``
take reshaped views (no allocation).

EKF state vector k (``NK`` = 26 slots, relative to ``XK``), ISO 8855, SI:
    KW    4  [rad/s]  wheel speeds (FL, FR, RL, RR)
    KVX      [m/s]    longitudinal speed of the CG, body frame
    KVY      [m/s]    lateral speed of the CG, left positive
    KR       [rad/s]  yaw rate
    KFX   4  [N]      longitudinal tire forces, wheel frame (random walks; the tire model is a
                      pseudo-measurement, see ``ecu.observer.ekf``)
    KFY   4  [N]      lateral tire forces, wheel frame (likewise)
    KT    4  [N m]    resultant wheel torques T_ij (the paper's unknown inputs, eq. 2)
    KBR      [rad/s]  gyro offset
    KBAY     [m/s^2]  lateral accelerometer offset
    KBAX     [m/s^2]  longitudinal accelerometer offset (includes a road grade's g sin)
    KDT   4  [N m/s]  torque rates (integrated random walk: torque ramps without lag)
Auxiliaries (relative to ``XAUX``):
    A_AYF, A_AYF_D     [m/s^2, m/s^3]  lateral acceleration through the roll filter (unity
                                       gain, 2nd order) and its rate: body roll = k_roll A_AYF
    A_AXF, A_AXF_D     [m/s^2, m/s^3]  longitudinal, pitch filter: nose-down pitch = -k_pitch A_AXF
    A_HF, A_HF_D       [m^2/s^4, m^2/s^5]  ay^2 through the heave filter (unity gain, 2nd
                                       order) and its rate: the body's heave (jacking forces)
    A_PSI              [rad]    yaw angle, the gyro integrated (offset and tilt removed)
    A_STARTED          [-]      1 once the filter was initialised from measurements
    A_LEARN_T          [s]      time spent in straight, steady driving (offsets learnt)
    A_NIS 7            [-]      low-passed normalised innovation squared: 4 wheels, gyro, ax, ay
    A_FZ 4             [N]      the loads of the current cycle (sent for it by the previous one)
    A_ROLL, A_PITCH    [rad]    body roll and pitch of the current cycle
    A_REJ 4            [-]      consecutive cycles wheel k failed the innovation gate
    A_CONV_T           [s]      time the filter has been consistent (CONVERGED)
    A_RESETS           [-]      re-initialisations after a divergence (never seen in tests)
    A_NIS_TIRE         [-]      low-passed NIS of the tire pseudo-measurements, worst of 8
    A_F0 4             [N]      Fy of the tire model at the updated state: the base of the
                                lateral forces' extrapolation to the estimate instant
    A_F0_SET           [-]      1 once a cycle of this filter was sent: A_F0, A_DP and A_FZ
                                hold its values (0 after a restart)
    A_DP 4             [rad]    the previous cycle's road-wheel angles (the steering's lead)
    A_FZ_T 4           [N]      the loads whose rolling resistance the torques T_ij hold
    A_OUT              [-]      bits of the inputs the integrity monitor took out of the
                                filter this cycle: 0..3 wheels, 4 gyro, 5 ax, 6 ay; 7 the
                                steering's zero offset not known yet; 8..11 wheel spikes
    A_OUT_PREV         [-]      A_OUT of the previous cycle
    A_NIS_NOW 3        [-]      this cycle's normalised innovation squared of the gyro, ax, ay
"""

from __future__ import annotations

from vecu.ecu.blocks import Block
from vecu.ecu.observer.slots import N_AUX, NK, X_EKF, X_INTEG

# EKF state vector (relative to XK): exactly NK slots (the covariance is NK x NK)
EKF_STATE_BLOCK = _k = Block("k: the ekf's state vector (relative to XK)", capacity=NK)
KW = _k.add("KW", 4, "rad/s", "wheel speeds FL, FR, RL, RR")
KVX = _k.add("KVX", 1, "m/s", "longitudinal speed of the CG, body frame")
KVY = _k.add("KVY", 1, "m/s", "lateral speed of the CG, left positive")
KR = _k.add("KR", 1, "rad/s", "yaw rate")
KFX = _k.add("KFX", 4, "N", "longitudinal tire forces, wheel frame")
KFY = _k.add("KFY", 4, "N", "lateral tire forces, wheel frame")
KT = _k.add("KT", 4, "N m", "resultant wheel torques")
KBR = _k.add("KBR", 1, "rad/s", "gyro offset")
KBAY = _k.add("KBAY", 1, "m/s^2", "lateral accelerometer offset")
KBAX = _k.add("KBAX", 1, "m/s^2", "longitudinal accelerometer offset (and road grade)")
KDT = _k.add("KDT", 4, "N m/s", "torque rates")
_k.close(globals(), exact=True)

# Blocks inside x (absolute): the ekf's part of x, from slots.X_EKF on
EKF_X_BLOCK = _x = Block("x[X_EKF:]: the ekf mode", start=X_EKF, capacity=X_INTEG - X_EKF)
XK = _x.add("XK", NK, "SI", "state vector (EKF_STATE_BLOCK)")
XP = _x.add("XP", NK * NK, "SI", "covariance, NK x NK, row-major")
XPHI = _x.add("XPHI", NK * NK, "-", "transition matrix of one cycle")
XW = _x.add("XW", NK * NK, "-", "work matrix")
XV = _x.add("XV", 6 * NK, "-", "six work vectors of NK: base, perturbed, stepped, H, P H^T, gain")
XAUX = _x.add("XAUX", N_AUX, "SI", "auxiliaries (AUX_BLOCK)")
_x.close(globals(), exact=True)

# Auxiliaries (relative to XAUX): at most N_AUX slots (ecu.observer.slots; raise it there)
AUX_BLOCK = _a = Block("x[XAUX:]: the ekf's auxiliaries (relative to XAUX)", capacity=N_AUX)
A_AYF = _a.add("A_AYF", 1, "m/s^2", "lateral acceleration through the roll filter")
A_AYF_D = _a.add("A_AYF_D", 1, "m/s^3", "its rate")
A_AXF = _a.add("A_AXF", 1, "m/s^2", "longitudinal acceleration through the pitch filter")
A_AXF_D = _a.add("A_AXF_D", 1, "m/s^3", "its rate")
A_PSI = _a.add("A_PSI", 1, "rad", "yaw angle, the gyro integrated (offset and tilt removed)")
A_STARTED = _a.add("A_STARTED", 1, "-", "1 once the filter was initialised from measurements")
A_LEARN_T = _a.add("A_LEARN_T", 1, "s", "time spent in straight, steady driving")
A_NIS = _a.add("A_NIS", 7, "-", "low-passed NIS: 4 wheels, gyro, ax, ay (M_* order)")
A_FZ = _a.add("A_FZ", 4, "N", "the loads of the current cycle")
A_ROLL = _a.add("A_ROLL", 1, "rad", "body roll of the current cycle")
A_PITCH = _a.add("A_PITCH", 1, "rad", "body pitch of the current cycle")
A_REJ = _a.add("A_REJ", 4, "cycles", "consecutive cycles wheel k failed the innovation gate")
A_CONV_T = _a.add("A_CONV_T", 1, "s", "time the filter has been consistent (CONVERGED)")
A_RESETS = _a.add("A_RESETS", 1, "-", "re-initialisations after a divergence")
A_NIS_TIRE = _a.add("A_NIS_TIRE", 1, "-", "low-passed NIS of the tire pseudo-measurements")
A_F0 = _a.add("A_F0", 4, "N", "Fy FL..RR of the tire model at the updated state")
A_F0_SET = _a.add("A_F0_SET", 1, "-", "1 once a cycle of this filter was sent")
A_DP = _a.add("A_DP", 4, "rad", "the previous cycle's road-wheel angles")
A_HF = _a.add("A_HF", 1, "m^2/s^4", "ay^2 through the heave filter")
A_HF_D = _a.add("A_HF_D", 1, "m^2/s^5", "its rate")
A_FZ_T = _a.add("A_FZ_T", 4, "N", "the loads whose rolling resistance the torques T_ij hold")
A_OUT = _a.add("A_OUT", 1, "bits", "inputs out of the filter this cycle (integrity, crosscheck)")
A_OUT_PREV = _a.add("A_OUT_PREV", 1, "bits", "A_OUT of the previous cycle")
A_NIS_NOW = _a.add("A_NIS_NOW", 3, "-", "this cycle's NIS of the gyro, ax and ay updates")
N_AUX_USED = _a.close(globals())

# Measurements in A_NIS order
M_WHEEL = 0  # 4
M_GYRO = 4
M_AX = 5
M_AY = 6
N_MEAS = 7
