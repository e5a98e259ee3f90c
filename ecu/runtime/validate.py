"""Input validation of one ECU cycle: freshness, E2E state, quality and plausibility.

Input message m (``slots.IN_*``) is valid in a cycle when all of these hold:
    E2E state machine of the message is VALID             (ecu.com.e2e)
    age <= G_TIMEOUT_CYCLES cycles since a frame was taken (3 x 10 ms)
    every value decoded finite (no invalid raw), quality < 2 (not "fault" / "n/a")
    plausible: wheel speeds <= G_WS_MAX and each within max(G_WS_SPREAD_ABS,
    G_WS_SPREAD_REL x median) of the median of the four; |ax|, |ay| <= G_ACC_MAX;
    |yaw rate| <= G_YAW_RATE_MAX; |SWA| <= G_SWA_MAX.
Ages count ECU cycles, not timestamps, so a jump of the clock cannot cause a false
timeout (a fixed-step ECU counts its own main-function calls, as AUTOSAR does).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com import e2e
from vecu.ecu.runtime.iomap import I_AX, I_AY, I_IMUQ, I_MSG, I_SASQ, I_SWA, I_WS, I_WSQ, I_YAW
from vecu.ecu.runtime.slots import (
    C_AGE,
    C_INVALIDATIONS,
    C_PLAUSIBILITY,
    C_TIMEOUTS,
    C_VALID_MASK,
    G_ACC_MAX,
    G_SWA_MAX,
    G_TIMEOUT_CYCLES,
    G_WS_MAX,
    G_WS_SPREAD_ABS,
    G_WS_SPREAD_REL,
    G_YAW_RATE_MAX,
    IN_IMU,
    IN_SAS,
    IN_WSF,
    N_IN,
)


@kernel
def median4(a: float, b: float, c: float, d: float) -> float:
    lo1, hi1 = (a, b) if a < b else (b, a)
    lo2, hi2 = (c, d) if c < d else (d, c)
    # the median of four is the mean of the two middle values
    return 0.5 * (max(lo1, lo2) + min(hi1, hi2))


@kernel
def _ok(v: float, limit: float) -> bool:
    return math.isfinite(v) and abs(v) <= limit


@kernel
def plausible(m: int, vals: np.ndarray, io: np.ndarray, cfg: np.ndarray) -> bool:
    """Quality and plausibility of the held values of input message m."""
    if m <= IN_WSF + 1:  # the two wheel-speed messages (IN_WSF, IN_WSR)
        w0 = vals[io[I_WS + 0]]
        w1 = vals[io[I_WS + 1]]
        w2 = vals[io[I_WS + 2]]
        w3 = vals[io[I_WS + 3]]
        med = median4(w0, w1, w2, w3)
        spread = max(cfg[G_WS_SPREAD_ABS], cfg[G_WS_SPREAD_REL] * abs(med))
        for k in range(2 * m, 2 * m + 2):
            w = vals[io[I_WS + k]]
            q = vals[io[I_WSQ + k]]
            if not _ok(w, cfg[G_WS_MAX]) or not (q < 2.0):
                return False
            # only judge against the others when all four are known
            if math.isfinite(med) and abs(w - med) > spread:
                return False
        return True
    if m == IN_IMU:
        return (
            _ok(vals[io[I_AX]], cfg[G_ACC_MAX])
            and _ok(vals[io[I_AY]], cfg[G_ACC_MAX])
            and _ok(vals[io[I_YAW]], cfg[G_YAW_RATE_MAX])
            and vals[io[I_IMUQ]] < 2.0
        )
    if m == IN_SAS:
        return _ok(vals[io[I_SWA]], cfg[G_SWA_MAX]) and vals[io[I_SASQ]] < 2.0
    return False


@kernel
def validate_inputs(
    vals: np.ndarray, rx: np.ndarray, io: np.ndarray, c: np.ndarray, cfg: np.ndarray
) -> int:
    """Judge the four inputs; updates the counters and returns the valid bit mask."""
    prev = c[C_VALID_MASK]
    mask = 0
    for m in range(N_IN):
        mi = io[I_MSG + m]
        fresh = c[C_AGE + m] <= cfg[G_TIMEOUT_CYCLES]
        sm_ok = rx[mi, e2e.RX_SM_STATE] == e2e.VALID
        plaus = plausible(m, vals, io, cfg) if rx[mi, e2e.RX_N_ACCEPTED] > 0 else False
        if rx[mi, e2e.RX_N_ACCEPTED] > 0 and not plaus:
            c[C_PLAUSIBILITY + m] += 1
        if fresh and sm_ok and plaus:
            mask |= 1 << m
        elif (prev >> m) & 1:
            c[C_INVALIDATIONS + m] += 1
            if not fresh:
                c[C_TIMEOUTS + m] += 1
    c[C_VALID_MASK] = mask
    return mask
