"""Named slots of the ekf mode: its state vector, covariance, scratch and auxiliaries inside ``x``.

The ekf mode keeps everything in the observer's flat state array ``x`` (``slots.new_state``),
after the UIO's slots, starting at ``slots.X_EKF``. Offsets below are absolute indices into
``x``; ``view_*`` helpers in ``ecu.observer.ekf`` take reshaped views (no allocation).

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

from ecu.observer.slots import N_AUX, NK, X_EKF

# EKF state vector (relative)
KW = 0
KVX = 4
KVY = 5
KR = 6
KFX = 7
KFY = 11
KT = 15
KBR = 19
KBAY = 20
KBAX = 21
KDT = 22
assert KDT + 4 == NK

# Blocks inside x (absolute)
XK = X_EKF  # state vector
XP = XK + NK  # covariance, NK x NK, row-major
XPHI = XP + NK * NK  # transition matrix of one cycle
XW = XPHI + NK * NK  # work matrix
XV = XW + NK * NK  # six work vectors of NK: base, perturbed, stepped, H, P H^T, gain
XAUX = XV + 6 * NK

# Auxiliaries (relative to XAUX)
A_AYF = 0
A_AYF_D = 1
A_AXF = 2
A_AXF_D = 3
A_PSI = 4
A_STARTED = 5
A_LEARN_T = 6
A_NIS = 7  # 7
A_FZ = 14  # 4
A_ROLL = 18
A_PITCH = 19
A_REJ = 20  # 4: consecutive cycles wheel k's speed failed the innovation gate
A_CONV_T = 24  # [s] time the filter has been consistent (CONVERGED)
A_RESETS = 25  # [-] re-initialisations after a divergence
A_NIS_TIRE = 26  # [-] low-passed NIS of the tire pseudo-measurements (worst wheel and axis)
A_F0 = 27  # 4: Fy FL..RR of the tire model at the updated state
A_F0_SET = 31
A_DP = 32  # 4
A_HF = 36
A_HF_D = 37
A_FZ_T = 38  # 4
A_OUT = 42  # bits: inputs out of the filter this cycle (ecu.runtime.integrity / crosscheck)
A_OUT_PREV = 43  # the bits of the previous cycle (a new one opens the covariance)
A_NIS_NOW = 44  # 3: this cycle's NIS of the gyro, ax and ay updates (before any gate)
assert A_NIS_NOW + 2 < N_AUX

# Measurements in A_NIS order
M_WHEEL = 0  # 4
M_GYRO = 4
M_AX = 5
M_AY = 6
N_MEAS = 7
