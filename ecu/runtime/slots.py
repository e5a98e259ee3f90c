"""Named slots of the ECU runtime's counters and configuration (int64 / float64 arrays).

Counters ``c`` (int64, ``new_counters``): everything the status frame and the exit
summary report. Per input message ``m`` (0 WHEEL_SPEED_FRONT, 1 WHEEL_SPEED_REAR,
2 IMU_ACCEL_YAW, 3 STEERING_ANGLE) there are four consecutive slots where noted.

Configuration ``cfg`` (float64, ``new_config``): thresholds of validation and timing.
"""

from __future__ import annotations

import numpy as np

INPUT_MESSAGES = ("WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR", "IMU_ACCEL_YAW", "STEERING_ANGLE")
IN_WSF, IN_WSR, IN_IMU, IN_SAS = range(4)
N_IN = 4

# --- counters (int64) ----------------------------------------------------------------
C_CYCLES = 0  # ECU cycles run
C_FRAMES_RX = 1  # frames drained from the bus (all IDs)
C_FRAMES_TAKEN = 2  # input frames whose data was taken
C_UNKNOWN_ID = 3  # frames with an ID that is neither an input nor ours
C_OWN_ECHO = 4  # our own frames seen again (loopback), ignored
C_FOREIGN_TX = 5  # frames with one of our IDs sent by another node
C_FOREIGN_UNTIL = 6  # cycle until which FOREIGN_TX is flagged
C_TX_FRAMES = 7  # frames sent
C_TX_ERRORS = 8  # send failures (CanOperationError, full TX buffer)
C_TX_DEGRADED_UNTIL = 9  # cycle until which TX_DEGRADED is flagged
C_RX_ERRORS = 10  # receive failures (bus errors raised by recv)
C_ERROR_FRAMES = 11  # error frames received
C_STAGE_OVERFLOW = 12  # frames dropped because more arrived in one cycle than staged
C_SATURATIONS = 13  # output signals saturated at their DBC range
C_QUANT_VIOLATIONS = 14  # output round trips off by more than LSB/2 (must stay 0)
C_NONFINITE = 15  # observer states that went non-finite and were re-initialised
C_DEADLINE_MISSES = 16  # real-time deadlines missed (set by the loop)
C_WORST_STEP_NS = 17  # worst cycle execution time in the current 1 s window [ns]
C_WORST_STEP_PREV_NS = 18  # worst of the previous window [ns]
C_LAST_STEP_NS = 19  # execution time of the previous cycle [ns] (set by the loop)
C_VALID_MASK = 20  # bit m set when input m is valid this cycle
C_OUTPUTS_VALID = 21  # 1 when the dependent estimates are sent as valid
C_RECOVERY_LEFT = 22  # cycles of good inputs still needed before outputs are valid again
C_INVALID_CYCLES = 23  # cycles with dependent outputs sent invalid
C_AGE = 24  # 4: cycles since the last frame of input m was taken
C_TIMEOUTS = 28  # 4: times input m timed out (valid -> timed out transitions)
C_PLAUSIBILITY = 32  # 4: cycles input m failed plausibility or quality
C_INVALIDATIONS = 36  # 4: valid -> invalid transitions of input m
C_OBSERVER_RUN = 40  # cycles the observer was stepped
C_TIME_JUMPS = 41  # cycles whose clock step was <= 0 or more than 5 periods
C_LAST_NOW_NS = 42  # clock of the previous cycle [ns]
C_MAX_QUANT_ERR_PPM = 43  # worst |round-trip error| / LSB seen, in parts per million
C_CONVERGED = 44  # observer convergence flag as sent
C_RX_THIS_CYCLE = 45  # 4: frames of input m received in the current cycle
C_BABBLING = 49  # 4: frames of input m ignored, more than G_MAX_RX_PER_CYCLE in one cycle
C_BABBLING_CYCLES = 53  # cycles in which some input sent more than G_MAX_RX_PER_CYCLE frames
C_COAST_LEFT = 54  # cycles the observer may still coast on the last valid inputs
C_COASTED = 55  # cycles the observer coasted (inputs invalid, last valid inputs held)
C_FROZEN = 56  # cycles the observer has been frozen in the current outage (coast spent)
C_RESYNCS = 57  # outages after which the speed states were re-synchronised
# integrity monitor (ecu.runtime.integrity), per wheel k where noted
C_SPIKES = 58  # 4: wheel-speed samples rejected as spikes (replaced by the prediction)
C_SPIKE_RUN = 62  # 4: spikes of wheel k in a row (a longer run is a real change: taken)
C_SPIKE_UNTIL = 66  # 4: cycle until which wheel k is flagged SPIKE
C_INCONSISTENT = 70  # 4: 1 while wheel k disagrees with the others (replaced by a substitute)
C_INCONSISTENT_CYCLES = 74  # 4: cycles wheel k was flagged inconsistent
C_OFFSET_FLAGS = 78  # bit 0 gyro, 1 ay, 2 ax offset beyond its plausible range (this cycle)
C_OFFSET_CYCLES = 79  # 3: cycles each offset was flagged (gyro, ay, ax)
C_QUALITY_CYCLES = 82  # 3: cycles the estimates were sent VALID, DEGRADED, INVALID (worst)
# sensor cross-checks (ecu.runtime.crosscheck) and the axles' front/rear check (integrity)
C_XFLAGS = 85  # bits XF_* of crosscheck: which sensor is found wrong (this cycle)
C_XFLAG_CYCLES = 86  # 9: cycles each XF_* bit was set (crosscheck.XF_NAMES)
C_GYRO_SPIKES = 95  # gyro samples rejected as spikes (replaced by the last one taken)
C_GYRO_SPIKE_RUN = 96  # gyro spikes in a row (a longer run is a step: taken, then judged)
C_GYRO_SPIKE_UNTIL = 97  # cycle until which the gyro is flagged SPIKE
C_AXLE_FLAG = 98  # 2: 1 while the front / rear axle is off as a whole (its wheels taken out)
C_XFLAGS_PREV = 100  # C_XFLAGS of the previous cycle
C_SETTLE_UNTIL = 101  # cycle until which the estimates settle after an input was taken out
C_GYRO_SCALE = 102  # 1 once the speed-scale check found the gyro's scale wrong (it stays out)
C_SCALE_UNSURE = 103  # 1 while ay = r v is off beyond speedscale.SCALE_UNSURE, unnamed
C_HELD = 104  # bits (steps.HELD_*): ay, ax, the steering held this cycle (a step, ``steps``)
C_INPUT_STEPS = 105  # steps of ay, ax or the steering held (a run of held cycles counts once)
N_COUNTERS = 106

# --- configuration (float64) ------------------------------------------------------------
G_TIMEOUT_CYCLES = 0  # an input older than this many cycles is timed out (3 periods)
G_RECOVERY_CYCLES = 1  # good cycles needed before dependent outputs are valid again
G_WS_MAX = 2  # [rad/s] plausible wheel-speed ceiling
G_WS_SPREAD_ABS = 3  # [rad/s] a wheel further than this from the median ...
G_WS_SPREAD_REL = 4  # [-] ... and further than this fraction of it is implausible
G_ACC_MAX = 5  # [m/s^2] plausible |ax|, |ay|
G_YAW_RATE_MAX = 6  # [rad/s] plausible |yaw rate|
G_SWA_MAX = 7  # [rad] plausible |steering-wheel angle|
G_SUBSTEPS = 8  # observer steps per ECU cycle
G_DT = 9  # [s] observer step
G_MODE = 10  # observer mode (MODE_PAPER / MODE_EXTENDED)
G_FLAG_CYCLES = 11  # how long TX_DEGRADED / FOREIGN_TX stay set after an event [cycles]
G_WINDOW_CYCLES = 12  # length of the worst-step-time window [cycles]
G_PERIOD_NS = 13  # [ns] ECU cycle period (for clock-jump detection)
G_MAX_RX_PER_CYCLE = 14  # frames of one input message decoded per cycle; more = babbling
G_COAST_CYCLES = 15  # cycles the observer coasts on the last valid inputs in an outage
# integrity monitor (ecu.runtime.integrity)
G_SPIKE_ABS = 16  # [rad/s] a wheel speed further than this ...
G_SPIKE_REL = 17  # [-] ... plus this share of the speed from its prediction is a spike
G_SPIKE_MAX = 18  # samples of one wheel rejected in a row at most (then: a real change)
G_SPIKE_FLAG = 19  # [cycles] a spike keeps its wheel flagged (and estimates DEGRADED)
G_CONS_LIMIT = 20  # [-] left/right disagreement of an axle beyond which a wheel is flagged
G_CONS_CLEAR = 21  # [-] ... and below which the flag clears (hysteresis)
G_CONS_TAU = 22  # [s] low-pass of the disagreement
G_CONS_VMIN = 23  # [m/s] below this speed the consistency check holds its state
G_OFS_GYRO = 24  # [rad/s] plausible |gyro offset|
G_OFS_AY = 25  # [m/s^2] plausible |ay offset|
G_OFS_AX = 26  # [m/s^2] plausible |ax offset| (a road grade's g sin included)
G_OFS_TAU = 27  # [s] low-pass of the offset monitor (straight, steady driving)
G_OFS_MIN_TIME = 28  # [s] straight driving seen before the monitor judges
G_CONS_MILD = 29  # [-] left/right disagreement flagged in mild driving (sensitive stage)
G_CONS_MILD_TAU = 30  # [s] its low-pass
G_FR_LIMIT = 31  # [-] front/rear disagreement of the axles' speeds flagged (mild driving)
G_FR_TAU = 32  # [s] its low-pass
G_FR_REF_TAU = 33  # [s] the speed reference (ax integrated) follows the wheels this slowly
G_X_TAU = 34  # [s] low-pass of the sensors' cross-checks (crosscheck)
G_GYRO_JUMP = 35  # [rad/s] a gyro sample this far from the last one taken is a spike
G_GYRO_LIMIT = 36  # [rad/s] gyro against the wheels' yaw rates: the limit's floor
G_AY_LIMIT = 37  # [m/s^2] ay against r v: the limit's floor
G_AX_LIMIT = 38  # [m/s^2] ax against the wheels' dv/dt: the limit's floor
G_STEER_LIMIT = 39  # [rad] road-wheel angle against L r / v in turns: the limit's floor
G_OFS_STEER = 40  # [rad] plausible |steering-wheel zero offset| (compensated up to it)
G_SETTLE_CYCLES = 41  # [cycles] estimates DEGRADED after an input was taken out (settling)
N_CONFIG = 42

DEFAULTS = {
    G_TIMEOUT_CYCLES: 3.0,
    G_RECOVERY_CYCLES: 10.0,
    G_WS_MAX: 400.0,
    G_WS_SPREAD_ABS: 15.0,
    G_WS_SPREAD_REL: 0.5,
    G_ACC_MAX: 30.0,
    G_YAW_RATE_MAX: 3.0,
    G_SWA_MAX: 15.0,
    G_SUBSTEPS: 10.0,
    G_DT: 0.001,
    G_MODE: 0.0,
    G_FLAG_CYCLES: 100.0,
    G_WINDOW_CYCLES: 100.0,
    G_PERIOD_NS: 10_000_000.0,
    # one frame per 10 ms period, plus one for the phase jitter between two free-running
    # 10 ms clocks (producer and ECU): two frames of one message can land in one cycle
    G_MAX_RX_PER_CYCLE: 2.0,
    # an E2E error burst keeps an input INVALID for ~6 frames; coast through such outages
    G_COAST_CYCLES: 10.0,
    # Spike gate: measured on every shipped scenario x 3 vehicles (realistic sensors), the
    # largest |w - w^| of a cycle was 1.1 rad/s (paper mode, brake onset) and 0.8 (ekf);
    # 2.5 rad/s + 5 % keeps a margin above that and catches a 3 rad/s single-sample spike.
    G_SPIKE_ABS: 2.5,
    G_SPIKE_REL: 0.05,
    G_SPIKE_MAX: 2.0,
    G_SPIKE_FLAG: 100.0,
    # An axle's wheels turn at the same slip (same brake pressure / open differential) up to
    # the load difference, which the check corrects for; measured left/right disagreement
    # (low-passed) on every shipped scenario x 3 vehicles: below 0.9 %; a 3 % mis-scaled wheel
    # crosses 2 % within ~0.15 s.
    G_CONS_LIMIT: 0.02,
    G_CONS_CLEAR: 0.012,
    G_CONS_TAU: 0.2,
    G_CONS_VMIN: 5.0,
    G_OFS_GYRO: 0.035,  # 2 deg/s (a MEMS gyro's offset spec is a few tenths)
    G_OFS_AY: 0.5,
    G_OFS_AX: 1.5,
    # straight-driving monitor: the rear wheels' yaw rate carries ~0.04 rad/s of ABS ripple per
    # sample, so 0.5 s of low-pass leaves ~0.004 rad/s (gyro) and ~0.07 m/s^2 (ay, times the
    # speed): far below the limits; an offset at 2x its limit is flagged after 0.5-0.7 s
    G_OFS_TAU: 0.5,
    G_OFS_MIN_TIME: 0.5,
    # The sensitive stages (mild driving: |ax| < 2, |ay| < 5 m/s^2, no wheel near lifting),
    # measured fault-free on the shipped scenarios x vehicles 1 and 2 (realistic sensors):
    # left/right 0.19 % (tau 0.3 s), front/rear 0.39 % (tau 0.5 s); the limits are ~2.3x and
    # ~2x those: a 1 % mis-scaled wheel is flagged within ~0.2 s, a 3 % axle within ~0.3 s.
    G_CONS_MILD: 0.0045,
    G_CONS_MILD_TAU: 0.3,
    G_FR_LIMIT: 0.008,
    G_FR_TAU: 0.5,
    G_FR_REF_TAU: 2.0,
    # cross-checks (ecu.runtime.crosscheck, whose docstring derives the limits' shapes)
    G_X_TAU: 0.3,
    G_GYRO_JUMP: 0.2,
    G_GYRO_LIMIT: 0.04,
    G_AY_LIMIT: 1.5,
    G_AX_LIMIT: 1.5,
    G_STEER_LIMIT: 0.01,
    G_OFS_STEER: 0.175,  # 10 deg of steering-wheel angle (alignment tolerance is a few)
    # what a faulty input pulled the states to before it was found relaxes within ~1 s
    # (measured: a rear axle 3 % off, found after 0.14 s, left the front Fx 700 N off)
    G_SETTLE_CYCLES: 100.0,
}


def new_counters() -> np.ndarray:
    return np.zeros(N_COUNTERS, dtype=np.int64)


def new_config(**overrides: float) -> np.ndarray:
    """Configuration with the defaults above; keyword overrides by slot name (``G_MODE=1``)."""
    cfg = np.zeros(N_CONFIG, dtype=np.float64)
    for k, v in DEFAULTS.items():
        cfg[k] = v
    for name, v in overrides.items():
        cfg[globals()[name]] = v
    return cfg
