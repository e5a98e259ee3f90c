"""Named slots of the ECU runtime's counters and configuration (int64 / float64 arrays).

Counters ``c`` (int64, ``new_counters``): everything the status frame and the exit
summary report. Per input message ``m`` (0 WHEEL_SPEED_FRONT, 1 WHEEL_SPEED_REAR,
2 IMU_ACCEL_YAW, 3 STEERING_ANGLE) there are four consecutive slots where noted.

Configuration ``cfg`` (float64, ``new_config``): thresholds of validation and timing.

Both are tables (``ecu.blocks.Block``): each slot's offset follows from the entries before
it; ``COUNTER_BLOCK.layout()`` and ``CONFIG_BLOCK.layout()`` list them.
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.blocks import Block

INPUT_MESSAGES = ("WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR", "IMU_ACCEL_YAW", "STEERING_ANGLE")
IN_WSF, IN_WSR, IN_IMU, IN_SAS = range(4)
N_IN = 4

# --- counters (int64) ----------------------------------------------------------------
# (name, width, unit, doc): each gets the next offset; a width of 4 is one per input message
# m or per wheel k
COUNTER_BLOCK = _c = Block("c: ECU counters", dtype="int64")
_c.section("the cycle: reception, transmission, timing, validation, observer")
C_CYCLES = _c.add("C_CYCLES", 1, "-", "ECU cycles run")
C_FRAMES_RX = _c.add("C_FRAMES_RX", 1, "-", "frames drained from the bus (all IDs)")
C_FRAMES_TAKEN = _c.add("C_FRAMES_TAKEN", 1, "-", "input frames whose data was taken")
C_UNKNOWN_ID = _c.add("C_UNKNOWN_ID", 1, "-", "frames with an ID that is neither an input nor ours")
C_OWN_ECHO = _c.add("C_OWN_ECHO", 1, "-", "our own frames seen again (loopback), ignored")
C_FOREIGN_TX = _c.add("C_FOREIGN_TX", 1, "-", "frames with one of our IDs sent by another node")
C_FOREIGN_UNTIL = _c.add("C_FOREIGN_UNTIL", 1, "-", "cycle until which FOREIGN_TX is flagged")
C_TX_FRAMES = _c.add("C_TX_FRAMES", 1, "-", "frames sent")
C_TX_ERRORS = _c.add("C_TX_ERRORS", 1, "-", "send failures (CanOperationError, full TX buffer)")
C_TX_DEGRADED_UNTIL = _c.add(
    "C_TX_DEGRADED_UNTIL", 1, "-", "cycle until which TX_DEGRADED is flagged"
)
C_RX_ERRORS = _c.add("C_RX_ERRORS", 1, "-", "receive failures (bus errors raised by recv)")
C_ERROR_FRAMES = _c.add("C_ERROR_FRAMES", 1, "-", "error frames received")
C_STAGE_OVERFLOW = _c.add(
    "C_STAGE_OVERFLOW", 1, "-", "frames dropped because more arrived in one cycle than staged"
)
C_SATURATIONS = _c.add("C_SATURATIONS", 1, "-", "output signals saturated at their DBC range")
C_QUANT_VIOLATIONS = _c.add(
    "C_QUANT_VIOLATIONS", 1, "-", "output round trips off by more than LSB/2 (must stay 0)"
)
C_NONFINITE = _c.add(
    "C_NONFINITE", 1, "-", "observer states that went non-finite and were re-initialised"
)
C_DEADLINE_MISSES = _c.add(
    "C_DEADLINE_MISSES", 1, "-", "real-time deadlines missed (set by the loop)"
)
C_WORST_STEP_NS = _c.add(
    "C_WORST_STEP_NS", 1, "ns", "worst cycle execution time in the current 1 s window"
)
C_WORST_STEP_PREV_NS = _c.add("C_WORST_STEP_PREV_NS", 1, "ns", "worst of the previous window")
C_LAST_STEP_NS = _c.add(
    "C_LAST_STEP_NS", 1, "ns", "execution time of the previous cycle (set by the loop)"
)
C_VALID_MASK = _c.add("C_VALID_MASK", 1, "-", "bit m set when input m is valid this cycle")
C_OUTPUTS_VALID = _c.add(
    "C_OUTPUTS_VALID", 1, "-", "1 when the dependent estimates are sent as valid"
)
C_RECOVERY_LEFT = _c.add(
    "C_RECOVERY_LEFT", 1, "-", "cycles of good inputs still needed before outputs are valid again"
)
C_INVALID_CYCLES = _c.add("C_INVALID_CYCLES", 1, "-", "cycles with dependent outputs sent invalid")
C_AGE = _c.add("C_AGE", 4, "-", "cycles since the last frame of input m was taken")
C_TIMEOUTS = _c.add(
    "C_TIMEOUTS", 4, "-", "times input m timed out (valid -> timed out transitions)"
)
C_PLAUSIBILITY = _c.add("C_PLAUSIBILITY", 4, "-", "cycles input m failed plausibility or quality")
C_INVALIDATIONS = _c.add("C_INVALIDATIONS", 4, "-", "valid -> invalid transitions of input m")
C_OBSERVER_RUN = _c.add("C_OBSERVER_RUN", 1, "-", "cycles the observer was stepped")
C_TIME_JUMPS = _c.add(
    "C_TIME_JUMPS", 1, "-", "cycles whose clock step was <= 0 or more than 5 periods"
)
C_LAST_NOW_NS = _c.add("C_LAST_NOW_NS", 1, "ns", "clock of the previous cycle")
C_MAX_QUANT_ERR_PPM = _c.add(
    "C_MAX_QUANT_ERR_PPM", 1, "-", "worst |round-trip error| / LSB seen, in parts per million"
)
C_CONVERGED = _c.add("C_CONVERGED", 1, "-", "observer convergence flag as sent")
C_RX_THIS_CYCLE = _c.add(
    "C_RX_THIS_CYCLE", 4, "-", "frames of input m received in the current cycle"
)
C_BABBLING = _c.add(
    "C_BABBLING", 4, "-", "frames of input m ignored, more than G_MAX_RX_PER_CYCLE in one cycle"
)
C_BABBLING_CYCLES = _c.add(
    "C_BABBLING_CYCLES",
    1,
    "-",
    "cycles in which some input sent more than G_MAX_RX_PER_CYCLE frames",
)
C_COAST_LEFT = _c.add(
    "C_COAST_LEFT", 1, "-", "cycles the observer may still coast on the last valid inputs"
)
C_COASTED = _c.add(
    "C_COASTED", 1, "-", "cycles the observer coasted (inputs invalid, last valid inputs held)"
)
C_FROZEN = _c.add(
    "C_FROZEN", 1, "-", "cycles the observer has been frozen in the current outage (coast spent)"
)
C_RESYNCS = _c.add("C_RESYNCS", 1, "-", "outages after which the speed states were re-synchronised")
_c.section("integrity monitor (vecu.ecu.runtime.integrity), per wheel k where the width is 4")
C_SPIKES = _c.add(
    "C_SPIKES", 4, "-", "wheel-speed samples rejected as spikes (replaced by the prediction)"
)
C_SPIKE_RUN = _c.add(
    "C_SPIKE_RUN", 4, "-", "spikes of wheel k in a row (a longer run is a real change: taken)"
)
C_SPIKE_UNTIL = _c.add("C_SPIKE_UNTIL", 4, "-", "cycle until which wheel k is flagged SPIKE")
C_INCONSISTENT = _c.add(
    "C_INCONSISTENT", 4, "-", "1 while wheel k disagrees with the others (replaced by a substitute)"
)
C_INCONSISTENT_CYCLES = _c.add(
    "C_INCONSISTENT_CYCLES", 4, "-", "cycles wheel k was flagged inconsistent"
)
C_OFFSET_FLAGS = _c.add(
    "C_OFFSET_FLAGS",
    1,
    "-",
    "bit 0 gyro, 1 ay, 2 ax offset beyond its plausible range (this cycle)",
)
C_OFFSET_CYCLES = _c.add("C_OFFSET_CYCLES", 3, "-", "cycles each offset was flagged (gyro, ay, ax)")
C_QUALITY_CYCLES = _c.add(
    "C_QUALITY_CYCLES", 3, "-", "cycles the estimates were sent VALID, DEGRADED, INVALID (worst)"
)
_c.section("sensor cross-checks (vecu.ecu.runtime.crosscheck), the axles' front/rear check")
C_XFLAGS = _c.add(
    "C_XFLAGS", 1, "-", "bits XF_* of crosscheck: which sensor is found wrong (this cycle)"
)
C_XFLAG_CYCLES = _c.add(
    "C_XFLAG_CYCLES", 9, "-", "cycles each XF_* bit was set (crosscheck.XF_NAMES)"
)
C_GYRO_SPIKES = _c.add(
    "C_GYRO_SPIKES", 1, "-", "gyro samples rejected as spikes (replaced by the last one taken)"
)
C_GYRO_SPIKE_RUN = _c.add(
    "C_GYRO_SPIKE_RUN", 1, "-", "gyro spikes in a row (a longer run is a step: taken, then judged)"
)
C_GYRO_SPIKE_UNTIL = _c.add(
    "C_GYRO_SPIKE_UNTIL", 1, "-", "cycle until which the gyro is flagged SPIKE"
)
C_AXLE_FLAG = _c.add(
    "C_AXLE_FLAG", 2, "-", "1 while the front / rear axle is off as a whole (its wheels taken out)"
)
C_XFLAGS_PREV = _c.add("C_XFLAGS_PREV", 1, "-", "C_XFLAGS of the previous cycle")
C_SETTLE_UNTIL = _c.add(
    "C_SETTLE_UNTIL", 1, "-", "cycle until which the estimates settle after an input was taken out"
)
C_GYRO_SCALE = _c.add(
    "C_GYRO_SCALE",
    1,
    "-",
    "1 once the speed-scale check found the gyro's scale wrong (it stays out)",
)
C_SCALE_UNSURE = _c.add(
    "C_SCALE_UNSURE", 1, "-", "1 while ay = r v is off beyond speedscale.SCALE_UNSURE, unnamed"
)
C_HELD = _c.add(
    "C_HELD",
    1,
    "-",
    "bits (steps.HELD_*): ay, ax, the steering held this cycle (a step, ``steps``)",
)
C_INPUT_STEPS = _c.add(
    "C_INPUT_STEPS",
    1,
    "-",
    "steps of ay, ax or the steering held (a run of held cycles counts once)",
)
C_SUM_FAULT = _c.add(
    "C_SUM_FAULT",
    1,
    "-",
    "bits (consistency.SUM_*): the forces' sums off M ax, M ay, the loads' off M g",
)
C_PENDING = _c.add(
    "C_PENDING",
    1,
    "-",
    "bits (pending.PEND_*): checks beyond a share of their limit this cycle, not yet judged",
)
C_STEPS_PENDING = _c.add(
    "C_STEPS_PENDING",
    1,
    "-",
    "steps of ay's residual or of ax that kept their check pending until explained (``steps``)",
)
C_IMU_YAW_MDEG = _c.add(
    "C_IMU_YAW_MDEG",
    1,
    "mdeg",
    "the IMU's mounting yaw the wheels and the gyro see (``imuyaw``; 0 until fitted)",
)
N_COUNTERS = _c.close(globals())

# --- configuration (float64) ------------------------------------------------------------
CONFIG_BLOCK = _g = Block("cfg: ECU configuration")
_g.section("validation, timing, observer")
G_TIMEOUT_CYCLES = _g.add(
    "G_TIMEOUT_CYCLES", 1, "-", "an input older than this many cycles is timed out (3 periods)"
)
G_RECOVERY_CYCLES = _g.add(
    "G_RECOVERY_CYCLES", 1, "-", "good cycles needed before dependent outputs are valid again"
)
G_WS_MAX = _g.add("G_WS_MAX", 1, "rad/s", "plausible wheel-speed ceiling")
G_WS_SPREAD_ABS = _g.add(
    "G_WS_SPREAD_ABS", 1, "rad/s", "a wheel further than this from the median ..."
)
G_WS_SPREAD_REL = _g.add(
    "G_WS_SPREAD_REL", 1, "-", "... and further than this fraction of it is implausible"
)
G_ACC_MAX = _g.add("G_ACC_MAX", 1, "m/s^2", "plausible |ax|, |ay|")
G_YAW_RATE_MAX = _g.add("G_YAW_RATE_MAX", 1, "rad/s", "plausible |yaw rate|")
G_SWA_MAX = _g.add("G_SWA_MAX", 1, "rad", "plausible |steering-wheel angle|")
G_SUBSTEPS = _g.add("G_SUBSTEPS", 1, "-", "observer steps per ECU cycle")
G_DT = _g.add("G_DT", 1, "s", "observer step")
G_MODE = _g.add("G_MODE", 1, "-", "observer mode (MODE_PAPER / MODE_EXTENDED)")
G_FLAG_CYCLES = _g.add(
    "G_FLAG_CYCLES", 1, "cycles", "how long TX_DEGRADED / FOREIGN_TX stay set after an event"
)
G_WINDOW_CYCLES = _g.add("G_WINDOW_CYCLES", 1, "cycles", "length of the worst-step-time window")
G_PERIOD_NS = _g.add("G_PERIOD_NS", 1, "ns", "ECU cycle period (for clock-jump detection)")
G_MAX_RX_PER_CYCLE = _g.add(
    "G_MAX_RX_PER_CYCLE", 1, "-", "frames of one input message decoded per cycle; more = babbling"
)
G_COAST_CYCLES = _g.add(
    "G_COAST_CYCLES", 1, "-", "cycles the observer coasts on the last valid inputs in an outage"
)
_g.section("integrity monitor (vecu.ecu.runtime.integrity)")
G_SPIKE_ABS = _g.add("G_SPIKE_ABS", 1, "rad/s", "a wheel speed further than this ...")
G_SPIKE_REL = _g.add(
    "G_SPIKE_REL", 1, "-", "... plus this share of the speed from its prediction is a spike"
)
G_SPIKE_MAX = _g.add(
    "G_SPIKE_MAX", 1, "-", "samples of one wheel rejected in a row at most (then: a real change)"
)
G_SPIKE_FLAG = _g.add(
    "G_SPIKE_FLAG", 1, "cycles", "a spike keeps its wheel flagged (and estimates DEGRADED)"
)
G_CONS_LIMIT = _g.add(
    "G_CONS_LIMIT", 1, "-", "left/right disagreement of an axle beyond which a wheel is flagged"
)
G_CONS_CLEAR = _g.add("G_CONS_CLEAR", 1, "-", "... and below which the flag clears (hysteresis)")
G_CONS_TAU = _g.add("G_CONS_TAU", 1, "s", "low-pass of the disagreement")
G_CONS_VMIN = _g.add(
    "G_CONS_VMIN", 1, "m/s", "below this speed the consistency check holds its state"
)
G_OFS_GYRO = _g.add("G_OFS_GYRO", 1, "rad/s", "plausible |gyro offset|")
G_OFS_AY = _g.add("G_OFS_AY", 1, "m/s^2", "plausible |ay offset|")
G_OFS_AX = _g.add("G_OFS_AX", 1, "m/s^2", "plausible |ax offset| (a road grade's g sin included)")
G_OFS_TAU = _g.add("G_OFS_TAU", 1, "s", "low-pass of the offset monitor (straight, steady driving)")
G_OFS_MIN_TIME = _g.add("G_OFS_MIN_TIME", 1, "s", "straight driving seen before the monitor judges")
G_CONS_MILD = _g.add(
    "G_CONS_MILD", 1, "-", "left/right disagreement flagged in mild driving (sensitive stage)"
)
G_CONS_MILD_TAU = _g.add("G_CONS_MILD_TAU", 1, "s", "its low-pass")
G_FR_LIMIT = _g.add(
    "G_FR_LIMIT", 1, "-", "front/rear disagreement of the axles' speeds flagged (mild driving)"
)
G_FR_TAU = _g.add("G_FR_TAU", 1, "s", "its low-pass")
G_FR_REF_TAU = _g.add(
    "G_FR_REF_TAU", 1, "s", "the speed reference (ax integrated) follows the wheels this slowly"
)
G_X_TAU = _g.add("G_X_TAU", 1, "s", "low-pass of the sensors' cross-checks (crosscheck)")
G_GYRO_JUMP = _g.add(
    "G_GYRO_JUMP", 1, "rad/s", "a gyro sample this far from the last one taken is a spike"
)
G_GYRO_LIMIT = _g.add(
    "G_GYRO_LIMIT", 1, "rad/s", "gyro against the wheels' yaw rates: the limit's floor"
)
G_AY_LIMIT = _g.add("G_AY_LIMIT", 1, "m/s^2", "ay against r v: the limit's floor")
G_AX_LIMIT = _g.add("G_AX_LIMIT", 1, "m/s^2", "ax against the wheels' dv/dt: the limit's floor")
G_STEER_LIMIT = _g.add(
    "G_STEER_LIMIT", 1, "rad", "road-wheel angle against L r / v in turns: the limit's floor"
)
G_OFS_STEER = _g.add(
    "G_OFS_STEER", 1, "rad", "plausible |steering-wheel zero offset| (compensated up to it)"
)
G_SETTLE_CYCLES = _g.add(
    "G_SETTLE_CYCLES", 1, "cycles", "estimates DEGRADED after an input was taken out (settling)"
)
N_CONFIG = _g.close(globals())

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
