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
N_COUNTERS = 58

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
N_CONFIG = 16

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
