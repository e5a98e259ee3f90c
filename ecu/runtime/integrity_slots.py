"""The integrity monitor's float states: one table for every module that keeps some.

They live in the observer's state array after the ekf's block, ``x[ob.X_INTEG:]`` (saved and
reset with the observer's states), ``ob.N_INTEG`` slots; the offsets below are relative to
``ob.X_INTEG`` (a kernel reads ``x[g + I_*]`` with ``g = ob.X_INTEG``). Each section is the
module that owns its entries and imports them from here; the order is the historical one
(the checks were added one after another), a new entry goes where it belongs or at the end,
and the table fails at import if it outgrows ``ob.N_INTEG`` (raise that then).
``INTEG_BLOCK.layout()`` lists it. Aliases: ``I_GYRO_OFS`` is ``I_OFS`` (speedscale and
crosscheck read its gyro and ay offsets), and crosscheck's own previous-cycle states are
``I_X_V_PREV`` / ``I_X_PRIMED`` (integrity has an ``I_V_PREV`` / ``I_PRIMED`` of its own).
"""

from __future__ import annotations

from vecu.ecu.blocks import Block
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.iomap import N_QUALITY

INTEG_BLOCK = _i = Block("x[X_INTEG:]: integrity monitor", capacity=ob.N_INTEG)
_i.section("vecu.ecu.runtime.integrity")
I_CONS = _i.add("I_CONS", 2, "-", "low-passed disagreement of the front and rear axle")
I_OFS = _i.add("I_OFS", 3, "SI", "low-passed gyro, ay, ax offsets seen in straight driving")
I_STRAIGHT_T = _i.add("I_STRAIGHT_T", 1, "s", "straight driving seen by the offset monitor")
I_V_PREV = _i.add("I_V_PREV", 1, "m/s", "mean wheel speed of the previous cycle")
I_PRIMED = _i.add("I_PRIMED", 1, "-", "1 once I_V_PREV holds a value")
I_SLIPS = _i.add("I_SLIPS", 4, "-", "scratch, the expected slips of this cycle")
_i.section("vecu.ecu.runtime.publish")
Q_SCRATCH = _i.add("Q_SCRATCH", N_QUALITY, "-", "scratch of the quality codes (iomap order)")
_i.section("vecu.ecu.runtime.integrity")
I_CONS_M = _i.add("I_CONS_M", 2, "-", "low-passed disagreement of the axles in mild driving")
_i.section("vecu.ecu.runtime.frontrear")
I_FR = _i.add("I_FR", 1, "-", "low-passed front/rear disagreement of the axles' speeds (mild)")
I_VREF = _i.add("I_VREF", 1, "m/s", "speed reference: ax integrated, pulled slowly to the wheels")
I_AXDEV = _i.add("I_AXDEV", 2, "-", "low-passed deviation of each axle's speed from I_VREF")
I_VREF_SET = _i.add("I_VREF_SET", 1, "-", "1 once I_VREF holds a value")
_i.section("vecu.ecu.runtime.crosscheck")
I_R_LAST = _i.add("I_R_LAST", 1, "rad/s", "the last yaw rate taken from the gyro")
I_GF = _i.add("I_GF", 2, "rad/s", "r_g - r_f low-passed slow, fast (residual.judge)")
I_GR = _i.add("I_GR", 2, "rad/s", "r_g - r_r")
I_GFR = _i.add("I_GFR", 2, "rad/s", "r_f - r_r")
I_AYR = _i.add("I_AYR", 2, "m/s^2", "ay - r v")
I_AXR = _i.add("I_AXR", 2, "m/s^2", "ax - dv/dt")
_i.section("vecu.ecu.runtime.axcheck")
I_AX_LIM = _i.add("I_AX_LIM", 1, "m/s^2", "ax's limit low-passed like its slow residual")
_i.section("vecu.ecu.runtime.steering")
I_DRES = _i.add("I_DRES", 2, "rad", "d - L r / v low-passed slow, fast (residual.judge)")
I_DOFS = _i.add("I_DOFS", 1, "rad", "learnt zero offset of the road-wheel angle")
_i.section("vecu.ecu.runtime.crosscheck")
I_DRDT = _i.add("I_DRDT", 1, "rad/s^2", "dr/dt of the yaw rate taken, smoothed (residual.rate)")
I_R_PREV = _i.add("I_R_PREV", 1, "rad/s", "the yaw rate taken, low-passed (RATE_SMOOTH)")
I_X_V_PREV = _i.add("I_X_V_PREV", 1, "m/s", "the wheels' median speed of the previous cycle")
I_DVDT = _i.add("I_DVDT", 1, "m/s^2", "low-passed dv/dt of the wheels' median speed")
I_X_PRIMED = _i.add("I_X_PRIMED", 1, "-", "1 once the previous-cycle states hold values")
_i.section("vecu.ecu.runtime.steering")
I_DOFS_T = _i.add("I_DOFS_T", 1, "s", "straight driving seen by the offset learning")
I_D_PREV = _i.add("I_D_PREV", 1, "rad", "the front road-wheel angle, low-passed (RATE_SMOOTH)")
I_DDT = _i.add("I_DDT", 1, "rad/s", "its rate of change, smoothed (residual.rate)")
_i.section("vecu.ecu.runtime.crosscheck")
I_RAW = _i.add("I_RAW", 3, "SI", "this cycle's gyro, ay, ax as measured (spikes removed)")
_i.section("vecu.ecu.runtime.speedscale")
I_RHO = _i.add("I_RHO", 1, "-", "low-passed ay / (r v) - 1 in steady turns (roll removed)")
I_RGW = _i.add("I_RGW", 1, "-", "low-passed r_gyro / r_wheels - 1 in the same turns")
I_RHO_T = _i.add("I_RHO_T", 1, "s", "steady turning seen by the check")
_i.section("vecu.ecu.runtime.steps")
I_LAST = _i.add("I_LAST", 4, "SI", "the last ay, ax, FL and FR road-wheel angle taken")
I_RUN = _i.add("I_RUN", 3, "cycles", "ay, ax, the steering held in a row")
I_STEP_DZ = _i.add("I_STEP_DZ", 3, "SI", "ay's residual's, ax's, the gyro's step, unexplained")
I_STEP_PRE = _i.add("I_STEP_PRE", 3, "SI", "their check's slow residual before the step")
I_STEP_AGE = _i.add("I_STEP_AGE", 3, "cycles", "cycles since the step (0: taken this cycle)")
I_STEP_RES = _i.add("I_STEP_RES", 2, "SI", "ay - r v, the gyro's r of the previous cycle")
_i.section("vecu.ecu.runtime.axcheck")
I_AX_OPPOSITE = _i.add("I_AX_OPPOSITE", 1, "cycles", "ax and dv/dt of opposite signs in a row")
_i.section("vecu.ecu.runtime.steps")
I_RG_RAW = _i.add("I_RG_RAW", 1, "rad/s", "the gyro's previous sample as measured")
I_FROZEN_RUN = _i.add("I_FROZEN_RUN", 1, "samples", "the gyro read exactly the same in a row")
I_RW_LP = _i.add("I_RW_LP", 1, "rad/s", "the wheels' yaw rate, low-passed (FROZEN_TAU)")
I_RW_FROZEN = _i.add("I_RW_FROZEN", 1, "rad/s", "I_RW_LP when the gyro's reading froze")
_i.section("vecu.ecu.runtime.crosscheck")
I_AY_SUB = _i.add("I_AY_SUB", 1, "m/s^2", "ay's substitute of the last cycle it was out")
I_AX_SUB = _i.add("I_AX_SUB", 1, "m/s^2", "ax's")
_i.section("vecu.ecu.runtime.aysteady")
I_AYS = _i.add("I_AYS", 1, "m/s^2", "the low-passed steady-turn residual")
I_AYS_T = _i.add("I_AYS_T", 1, "s", "steady turning seen in a row")
I_AYS_BAD = _i.add("I_AYS_BAD", 1, "-", "1 while the steady-turn residual says ay is off")
_i.section("vecu.ecu.runtime.integrity: the second hypothesis (ax := the wheels' dv/dt)")
I_SLIPS_ALT = _i.add("I_SLIPS_ALT", 4, "-", "scratch, the expected slips with that ax")
I_CONS_ALT = _i.add("I_CONS_ALT", 2, "-", "low-passed disagreement of the axles with them")
I_CONS_M_ALT = _i.add("I_CONS_M_ALT", 2, "-", "the same in mild driving")
I_AX_EXPLAINS = _i.add("I_AX_EXPLAINS", 1, "s", "only the IMU's ax made an axle disagree, in a row")
_i.section("vecu.ecu.runtime.axcheck")
I_AX_WHEELS = _i.add("I_AX_WHEELS", 1, "-", "1 while ax is out as named by the wheels' consistency")
_i.section("vecu.ecu.runtime.integrity: the peak hold (slips.PEAK_RELEASE)")
I_PEAK_HELD = _i.add("I_PEAK_HELD", 1, "-", "1 while a wheel's share of M ax is near its peak")
I_CONS_PEAK = _i.add("I_CONS_PEAK", 2, "-", "the axles' residual low-passed on through the hold")
_i.section("vecu.ecu.runtime.frontrear")
I_FR_FAST = _i.add("I_FR_FAST", 1, "-", "I_FR low-passed over FR_FAST_TAU (a step of an axle)")
I_AXDEV_FAST = _i.add("I_AXDEV_FAST", 2, "-", "I_AXDEV over FR_FAST_TAU")
I_MILD_T = _i.add("I_MILD_T", 1, "s", "mild driving seen in a row")
_i.section("vecu.ecu.runtime.frozenwheel")
I_WF_LAST = _i.add("I_WF_LAST", 4, "rad/s", "each wheel's last fresh reading")
I_WF_RUN = _i.add("I_WF_RUN", 4, "samples", "fresh samples in a row that repeated it")
I_WF_V0 = _i.add("I_WF_V0", 16, "m/s", "wheel j's speed when wheel k's run began, at 4 k + j")
I_WF_RATE = _i.add(
    "I_WF_RATE", 4, "-", "share of wheel k's fresh samples that repeated, low-passed"
)
I_WF_RATE0 = _i.add("I_WF_RATE0", 4, "-", "that share when its run began")
_i.section("vecu.ecu.runtime.consistency")
I_SUM_MS = _i.add(
    "I_SUM_MS", 3, "-", "running mean squares of r_x, r_y [g^2] and mean of r_z [-] (the sums)"
)
_i.section("vecu.ecu.runtime.imuyaw")
I_MY_LP = _i.add("I_MY_LP", 5, "SI", "low-passed ax, ay [m/s^2], r v, r Vy [m/s^2], r [rad/s]")
I_MY_FIT = _i.add("I_MY_FIT", 2, "m^2/s^4", "the mounting yaw's fit: mean res reg, mean reg^2")
I_MY_T = _i.add("I_MY_T", 1, "s", "samples the fit took, up to MY_TAU")
I_MY_ON = _i.add("I_MY_ON", 1, "-", "1 while the fit keeps ax and ay pending")
_i.section("vecu.ecu.runtime.steering")
I_STEER_STEP = _i.add("I_STEER_STEP", 1, "-", "1 while a step of the steering is unexplained")
_i.section("vecu.ecu.runtime.speedscale")
I_SS_PREV = _i.add("I_SS_PREV", 4, "m/s", "each wheel's speed w R of the previous cycle")
I_SS_AGE = _i.add("I_SS_AGE", 1, "cycles", "since I_SS_PREV was taken (0: not moving, none)")
I_SS_STEP = _i.add("I_SS_STEP", 1, "-", "the wheels' common step not yet explained, of v")
I_SS_T0 = _i.add("I_SS_T0", 1, "s", "I_RHO_T when that step came")
N_INTEG_USED = _i.close(globals())

I_GYRO_OFS = I_OFS  # speedscale's and crosscheck's name: the monitor's gyro and ay offsets
