"""Step 5 of the ECU cycle: the estimates into the output codec's values, and the round trip.

``publish`` writes every output signal for this cycle: the dependent estimates (torques,
Fx, Fy, speeds, angles) from the observer state while all inputs are valid and the
recovery hold is over, NaN otherwise (the codec sends NaN as the signal's invalid raw);
FZ from the observer while it runs, from the quasi-static eq. 16 on the measured ax, ay
while it is frozen (the ekf mode: its load model, which follows the IMU through a freeze),
NaN when the IMU is invalid; T^ NaN on a wheel flagged not
observable; yaw angle wrapped to [-pi, pi) with whole turns in YAW_TURNS; the status
frame's fields. ``check_round_trip`` decodes each frame just encoded and counts every
finite, unsaturated value more than LSB/2 away from what was meant.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com import kernels
from vecu.ecu.com.layout import F_OFFSET, F_SCALE, KIND_DATA, M_FIRST_SIG, M_LENGTH, M_N_SIG, S_KIND
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.model import wheel_load
from vecu.ecu.observer.params import P_H, P_LF, P_LR
from vecu.ecu.runtime.integrity_slots import Q_SCRATCH
from vecu.ecu.runtime.iomap import (
    I_AX,
    I_AY,
    N_QUALITY,
    O_BETA,
    O_CONV,
    O_CYCLE,
    O_FOREIGN,
    O_FX,
    O_FY,
    O_FZ,
    O_MISSES,
    O_MODE,
    O_R,
    O_T,
    O_TURNS,
    O_TXDEG,
    O_VALID,
    O_VX,
    O_VY,
    O_WORST,
    O_WQ,
    O_YAW,
)
from vecu.ecu.runtime.quality import apply_quality, finish_quality
from vecu.ecu.runtime.slots import (
    C_CONVERGED,
    C_CYCLES,
    C_DEADLINE_MISSES,
    C_FOREIGN_UNTIL,
    C_INVALID_CYCLES,
    C_MAX_QUANT_ERR_PPM,
    C_OBSERVER_RUN,
    C_OUTPUTS_VALID,
    C_QUANT_VIOLATIONS,
    C_RECOVERY_LEFT,
    C_TX_DEGRADED_UNTIL,
    C_WORST_STEP_NS,
    C_WORST_STEP_PREV_NS,
    G_MODE,
    IN_IMU,
    N_IN,
)

ALL_VALID = (1 << N_IN) - 1
TWO_PI = 2.0 * math.pi


@kernel
def publish(mask, in_val, io, x, y, p, out_val, c, cfg) -> None:
    valid = mask == ALL_VALID and c[C_RECOVERY_LEFT] == 0 and c[C_OBSERVER_RUN] > 0
    c[C_OUTPUTS_VALID] = 1 if valid else 0
    if not valid:
        c[C_INVALID_CYCLES] += 1
    nan = np.nan
    for k in range(4):
        q = y[ob.QUALITY + k] if valid else 3.0
        out_val[io[O_WQ + k]] = q
        out_val[io[O_T + k]] = x[ob.T + k] if (valid and q != ob.Q_NOT_OBSERVABLE) else nan
        out_val[io[O_FX + k]] = x[ob.FX + k] if valid else nan
        out_val[io[O_FY + k]] = x[ob.FY + k] if valid else nan
    imu_ok = (mask >> IN_IMU) & 1
    for k in range(4):
        if not imu_ok:
            out_val[io[O_FZ + k]] = nan
        elif valid or (np.int64(cfg[G_MODE]) == ob.MODE_EKF and c[C_OBSERVER_RUN] > 0):
            # (the ekf mode's loads follow the IMU through a freeze: ekf_start.ekf_freeze)
            out_val[io[O_FZ + k]] = y[ob.FZ + k]
        else:  # observer frozen: the quasi-static loads of eq. 16 from the measured ax, ay
            share_f = p[P_LR] / (p[P_LF] + p[P_LR])
            out_val[io[O_FZ + k]] = wheel_load(
                p, k, in_val[io[I_AX]], in_val[io[I_AY]], share_f, p[P_H]
            )
    if valid:
        psi = x[ob.PSI]
        turns = math.floor((psi + math.pi) / TWO_PI)
        out_val[io[O_VX]] = x[ob.VX]
        out_val[io[O_VY]] = x[ob.VY]
        out_val[io[O_R]] = x[ob.R]
        out_val[io[O_YAW]] = psi - turns * TWO_PI
        out_val[io[O_TURNS]] = turns
        out_val[io[O_BETA]] = y[ob.SIDESLIP]
    else:
        for s in (O_VX, O_VY, O_R, O_YAW, O_TURNS, O_BETA):
            out_val[io[s]] = nan
    conv = 1 if (valid and y[ob.CONVERGED] > 0.5) else 0
    c[C_CONVERGED] = conv
    # status frame
    cyc = c[C_CYCLES]
    out_val[io[O_MODE]] = cfg[G_MODE]
    for m in range(N_IN):
        out_val[io[O_VALID + m]] = (mask >> m) & 1
    out_val[io[O_CONV]] = conv
    out_val[io[O_TXDEG]] = 1.0 if cyc < c[C_TX_DEGRADED_UNTIL] else 0.0
    out_val[io[O_FOREIGN]] = 1.0 if cyc < c[C_FOREIGN_UNTIL] else 0.0
    worst = max(c[C_WORST_STEP_NS], c[C_WORST_STEP_PREV_NS])
    out_val[io[O_WORST]] = min(worst * 1e-9, 0.065535)
    out_val[io[O_MISSES]] = min(c[C_DEADLINE_MISSES], 255)
    out_val[io[O_CYCLE]] = cyc % 256
    # a quality per estimate, the sensor diagnostics (quality.py); scratch in x's integrity block
    q = x[ob.X_INTEG + Q_SCRATCH : ob.X_INTEG + Q_SCRATCH + N_QUALITY]
    apply_quality(valid, io, x, y, c, cfg, out_val, q)
    finish_quality(io, c, out_val, q)


@kernel
def check_round_trip(mi, out_val, out_bytes, out_msg, out_sig, out_sigf, c) -> None:
    """Decode what was just encoded: every finite, unsaturated value within LSB/2."""
    word = kernels.load_word(out_bytes[mi], 0, out_msg[mi, M_LENGTH])
    first = out_msg[mi, M_FIRST_SIG]
    for k in range(first, first + out_msg[mi, M_N_SIG]):
        if out_sig[k, S_KIND] != KIND_DATA or not math.isfinite(out_val[k]):
            continue
        raw = kernels.extract_raw(word, out_sig[k, 0], out_sig[k, 1], out_sig[k, 2])
        phys = raw * out_sigf[k, F_SCALE] + out_sigf[k, F_OFFSET]
        lsb = abs(out_sigf[k, F_SCALE])
        at_end = raw == out_sig[k, 3] or raw == out_sig[k, 4]
        if at_end and abs(phys - out_val[k]) > 0.5 * lsb:  # saturated: counted elsewhere
            continue
        err = abs(phys - out_val[k]) / lsb
        ppm = np.int64(err * 1e6)
        if ppm > c[C_MAX_QUANT_ERR_PPM]:
            c[C_MAX_QUANT_ERR_PPM] = ppm
        if err > 0.5 + 1e-9:
            c[C_QUANT_VIOLATIONS] += 1
