"""The IMU's mounting yaw seen from the wheels and the gyro: the accelerometers pending while
it is off.

Part of the sensors' cross-checks (``ecu.runtime.crosscheck.check_sensors``), every mode. An
IMU turned by psi about z reads, of the body's specific forces f_x, f_y (SI, m/s^2; roll and
pitch gravity in them where the IMU reads gravity):
    ax_m = cos psi f_x + sin psi f_y        ay_m = -sin psi f_x + cos psi f_y
so where the body's own f_x or f_y is known without the IMU, the other axis says tan psi:
    B  a turn at a steady speed (|dv/dt| < MY_DVDT): f_x = dv/dt - r Vy (the wheels' median's
       dv/dt, the observer's Vy of the previous cycle), regressor ay_m:
           ax_m - dv/dt + r Vy = tan psi ay_m
    A  straight (|r| < MY_R_STRAIGHT) while braking or accelerating: f_y = r v, regressor ax_m:
           -(ay_m - b_ay - r v) = tan psi ax_m
(b_ay and the gyro's offset in r: the straight-driving monitor's, ``integrity``; its ax offset
is not taken: it wandered by 0.8 m/s^2 over a double lane change, 7 deg of a fit in its
turns). Both are low-passed (MY_IN_TAU, as the wheels' dv/dt) and fitted together by least
squares with exponential forgetting over the samples that qualify (MY_TAU of them). Once the
fit holds MY_EVIDENCE of information it is counted in C_IMU_YAW_MDEG [mdeg], and beyond
MY_PENDING (until it falls below MY_RELEASE) both accelerometers' checks are pending
(``pending``: PEND_AX and PEND_AY, what rests on ax and ay is DEGRADED).
Why pending and not a correction or a verdict: the fit cannot tell a turned IMU from an ax
offset that arises in a turn (a 1 m/s^2 offset from 2 s read 7-12 deg; a road's grade does the
same), nor, in a braking, from an ay offset; with the fit's angle taken out of ax and ay, the
integrity bench's MISS cells (ekf) went 18 -> 11 for a 5 deg mounting yaw and 0 -> 6 for the
1 m/s^2 ax offset. Both leave the accelerometers wrong: DEGRADED is right for either.
Measured (multi-body plant, vehicles 1-3, the ten shipped scenarios, realistic and offsets
presets, the fit once it holds MY_EVIDENCE): fault-free at most 2.65 deg (vehicle 3's straight
stop, its plant's loads non-physical there; 2.5 deg in its sine with dwell at the friction
limit, the observer's Vy off there; vehicles 1 and 2 at most 2.2; the ideal preset's IMU in
the extended mode, whose Vy is off on vehicle 3, read 3.24 deg in its ramp steer and pends
there: 46 of its 1201 cycles more DEGRADED, accuracy bench), and the false-alarm
campaign's 288 runs kept the same DEGRADED share; a 5 deg mounting yaw from 2 s read 4.0-6.4
deg (vehicle 3's straight stop and braking with release 1.8 and 2.3: too short to fit),
beyond MY_PENDING on 58 of 60 runs, 50 of them within 1 s and 38 within 0.5 s (the calibration
drive's first turn comes 5.5 s after the onset). MY_TAU was 1 s and MY_EVIDENCE 8: fault-free
at most 2.0 deg, 36 of the 60 within 1 s; the fit's angle approaches a new one as
1 - exp(-t / MY_TAU) of qualifying time, so the right samples of a turn before the fault held
it back (integrity bench, ekf: a 5 deg mounting yaw's MISS cells 13 -> 8, Vx 2 -> 0, T 8 -> 5).
Not judged while the gyro, ax or ay is out or a step of an input is held (``steps``).
"""

from __future__ import annotations

import math

from vecu.common.jit import kernel
from vecu.ecu.observer import slots as ob
from vecu.ecu.runtime.integrity_slots import I_GYRO_OFS, I_MY_FIT, I_MY_LP, I_MY_ON, I_MY_T
from vecu.ecu.runtime.pending import PEND_AX, PEND_AY
from vecu.ecu.runtime.residual import DT, lowpass
from vecu.ecu.runtime.slots import C_IMU_YAW_MDEG, C_PENDING

MY_IN_TAU = 0.1  # [s] low-pass of the inputs (crosscheck's DVDT_TAU: the wheels' dv/dt)
MY_TAU = 0.5  # [s] forgetting of the fit, in qualifying samples (module docstring)
MY_EVIDENCE = 4.0  # [m^2/s^4 s] the fit's information (mean reg^2 times its samples' time,
# up to MY_TAU) before it is taken: 0.16 s of a 5 m/s^2 turn, 0.45 s of a 3 m/s^2 braking; a
# manoeuvre below 2.8 m/s^2 alone never gives it (its mean reg^2 stays under 8)
MY_V = 3.0  # [m/s] moving
MY_AY = 2.0  # [m/s^2] |ay| of a turn (B)
MY_DVDT = 0.5  # [m/s^2] |dv/dt| of a steady speed (B): beyond, the slips' change and the
# pitch's gravity in ax grow with it (measured: an accelerating turn read -1.8 deg at 2.0)
MY_R_STRAIGHT = 0.03  # [rad/s] |yaw rate| of straight driving (A)
MY_AX = 1.0  # [m/s^2] |ax| of a speed change (A)
MY_PENDING = math.tan(math.radians(3.0))  # [-] tan psi beyond which ax and ay are pending ...
MY_RELEASE = math.tan(math.radians(1.5))  # [-] ... until it falls below this


@kernel
def mounting_yaw(u, x, c, g: int, v: float, r: float, dvdt: float, judged: bool) -> None:
    """One cycle of the fit of the module docstring on u's ax and ay; C_IMU_YAW_MDEG, and
    PEND_AX | PEND_AY while the fit is off. ``v`` [m/s] the wheels' speed, ``r`` [rad/s] the
    yaw rate taken, ``dvdt`` [m/s^2] the wheels' median's dv/dt, ``judged``: the gyro, ax and
    ay are in and no step is held this cycle."""
    a = DT / MY_IN_TAU
    r_c = r - x[g + I_GYRO_OFS]
    ax_l = lowpass(x, g + I_MY_LP, u[ob.AX], a)
    ay_l = lowpass(x, g + I_MY_LP + 1, u[ob.AY] - x[g + I_GYRO_OFS + 1], a)
    rv_l = lowpass(x, g + I_MY_LP + 2, r_c * v, a)
    rvy_l = lowpass(x, g + I_MY_LP + 3, r_c * x[ob.VY], a)
    r_l = lowpass(x, g + I_MY_LP + 4, r_c, a)
    if judged and v > MY_V:
        reg, res, fit = 0.0, 0.0, False
        if abs(ay_l) > MY_AY and abs(dvdt) < MY_DVDT:  # B: a turn at a steady speed
            reg, res, fit = ay_l, ax_l - dvdt + rvy_l, True
        elif abs(r_l) < MY_R_STRAIGHT and abs(ax_l) > MY_AX:  # A: straight, a speed change
            reg, res, fit = ax_l, rv_l - ay_l, True
        if fit:
            b = DT / MY_TAU
            lowpass(x, g + I_MY_FIT, res * reg, b)
            lowpass(x, g + I_MY_FIT + 1, reg * reg, b)
            x[g + I_MY_T] = min(x[g + I_MY_T] + DT, MY_TAU)
    if x[g + I_MY_FIT + 1] * x[g + I_MY_T] < MY_EVIDENCE:
        return
    tan_psi = x[g + I_MY_FIT] / x[g + I_MY_FIT + 1]
    c[C_IMU_YAW_MDEG] = round(math.degrees(math.atan(tan_psi)) * 1000.0)
    if abs(tan_psi) > MY_PENDING:
        x[g + I_MY_ON] = 1.0
    elif abs(tan_psi) < MY_RELEASE:
        x[g + I_MY_ON] = 0.0
    if x[g + I_MY_ON] != 0.0:
        c[C_PENDING] |= PEND_AX | PEND_AY
