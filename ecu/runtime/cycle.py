"""One ECU cycle as a fixed sequence, compiled: receive -> validate -> observe -> publish.

    1. clock check     a step <= 0 or > 5 periods is counted as a clock jump (ages are
                       cycle counts, so a jump causes no false timeout)
    2. receive         every staged frame: one of our own IDs -> own echo (same bytes as
                       we sent: ignored) or foreign transmitter (counted, flagged 1 s);
                       an input ID -> ``kernels.decode_frame`` (E2E, length, range),
                       except frames beyond the G_MAX_RX_PER_CYCLE-th of one input in
                       this cycle (babbling: counted, ignored unchecked);
                       anything else -> unknown ID (counted, ignored)
    3. validate        ``validate.validate_inputs``: E2E state, age, quality, plausibility
    4. observe         all inputs valid: hold u (wheel speeds, ax, ay, yaw rate, road-wheel
                       angles from the steering-wheel angle), let the integrity monitor
                       replace spikes and inconsistent wheels (``integrity.check_wheels``),
                       run the mode's cycle (paper / extended: G_SUBSTEPS observer steps of
                       G_DT; ekf: ``ekf.ekf_cycle``), then judge the sensor offsets
                       (``integrity.check_offsets``) and the forces' sums against M ax,
                       M ay and M g (``consistency``); any input invalid: the observer
                       coasts for G_COAST_CYCLES cycles on the last valid wheel speeds
                       and on whichever of IMU and steering is still valid, then is
                       frozen (the yaw angle goes on with the gyro while the IMU is
                       valid); after a freeze the speed states are re-synchronised from
                       the measurements
    5. publish         (``publish.py``) estimates into the output codec's values;
                       dependent estimates NaN (sent as their invalid raw) while inputs
                       are invalid and for G_RECOVERY_CYCLES cycles after they are valid
                       again; a quality per estimate (``quality.py``: VALID, DEGRADED,
                       INVALID) and the sensor diagnostics; encode every output frame
                       (round, saturate, E2E) and check each round trip
Dependencies (paper model): every estimate depends on the wheel speeds, the steering
angle and the IMU (the loads of eq. 16 feed the tire forces), except FZ, which depends on
the IMU alone and stays valid when the wheel speeds or the steering angle fail.
Detection: an input that stops is timed out at the 4th cycle without a frame, so the
dependent estimates are sent invalid at most 40 ms after the cycle that took its last
good frame. Measured from when the producer sent that frame, add the reception
latency: up to one cycle when producer and ECU run on unaligned clocks, so < 50 ms
(zero in lockstep, where the ECU drains the frames of its own instant).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com import e2e, kernels
from vecu.ecu.com.layout import M_LENGTH
from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf import ekf_cycle
from vecu.ecu.observer.ekf_slots import A_STARTED, XAUX
from vecu.ecu.observer.ekf_start import ekf_freeze
from vecu.ecu.observer.params import P_RR
from vecu.ecu.observer.uio import observer_init, observer_substeps, steering_to_road_wheel
from vecu.ecu.runtime.consistency import check_consistency
from vecu.ecu.runtime.integrity import check_offsets, check_wheels, reprime
from vecu.ecu.runtime.iomap import (
    I_AX,
    I_AY,
    I_MSG,
    I_SWA,
    I_WS,
    I_YAW,
    O_SAT,
    O_STATUS_MSG,
)
from vecu.ecu.runtime.publish import check_round_trip, publish
from vecu.ecu.runtime.residual import mean_wheel_speed
from vecu.ecu.runtime.slots import (
    C_AGE,
    C_BABBLING,
    C_BABBLING_CYCLES,
    C_COAST_LEFT,
    C_COASTED,
    C_CYCLES,
    C_FOREIGN_TX,
    C_FOREIGN_UNTIL,
    C_FRAMES_RX,
    C_FRAMES_TAKEN,
    C_FROZEN,
    C_LAST_NOW_NS,
    C_LAST_STEP_NS,
    C_NONFINITE,
    C_OBSERVER_RUN,
    C_OWN_ECHO,
    C_RECOVERY_LEFT,
    C_RESYNCS,
    C_RX_THIS_CYCLE,
    C_SATURATIONS,
    C_TIME_JUMPS,
    C_UNKNOWN_ID,
    C_WORST_STEP_NS,
    C_WORST_STEP_PREV_NS,
    G_COAST_CYCLES,
    G_DT,
    G_FLAG_CYCLES,
    G_MAX_RX_PER_CYCLE,
    G_MODE,
    G_PERIOD_NS,
    G_RECOVERY_CYCLES,
    G_SUBSTEPS,
    G_WINDOW_CYCLES,
    IN_IMU,
    IN_SAS,
    N_IN,
)
from vecu.ecu.runtime.validate import validate_inputs

ALL_VALID = (1 << N_IN) - 1
TWO_PI = 2.0 * math.pi


@kernel
def _receive(n, b, now_ns) -> None:
    """Step 2 (module docstring) over the ``n`` staged frames of the bundle ``b``."""
    st_ids, st_len, st_data, st_res = b.st_ids, b.st_len, b.st_data, b.st_res
    in_id2msg, out_id2msg, out_msg, out_bytes = b.in_id2msg, b.out_id2msg, b.out_msg, b.out_bytes
    io, c, cfg = b.io, b.c, b.cfg
    for j in range(n):
        fid = st_ids[j]
        c[C_FRAMES_RX] += 1
        if 0 <= fid < out_id2msg.size and out_id2msg[fid] >= 0:
            omi = out_id2msg[fid]
            length = out_msg[omi, M_LENGTH]  # the DBC's; the row of out_bytes may be longer
            same = st_len[j] == length
            if same:
                for q in range(length):
                    if st_data[8 * j + q] != out_bytes[omi, q]:
                        same = False
                        break
            if same:
                c[C_OWN_ECHO] += 1
            else:
                c[C_FOREIGN_TX] += 1
                c[C_FOREIGN_UNTIL] = c[C_CYCLES] + np.int64(cfg[G_FLAG_CYCLES])
            st_res[j] = kernels.REJECT_UNKNOWN_ID
            continue
        if fid < 0 or fid >= in_id2msg.size or in_id2msg[fid] < 0:
            c[C_UNKNOWN_ID] += 1
            st_res[j] = kernels.REJECT_UNKNOWN_ID
            continue
        mi = in_id2msg[fid]
        m = 0
        while m < N_IN and io[I_MSG + m] != mi:
            m += 1
        if m < N_IN:
            c[C_RX_THIS_CYCLE + m] += 1
            if c[C_RX_THIS_CYCLE + m] > cfg[G_MAX_RX_PER_CYCLE]:
                # babbling: ignored before any check, so the flood neither changes the
                # E2E state nor costs more than G_MAX_RX_PER_CYCLE decodes per input
                c[C_BABBLING + m] += 1
                st_res[j] = kernels.REJECT_BABBLING
                continue
        r = kernels.decode_frame(
            mi, st_data, 8 * j, st_len[j], now_ns,
            b.in_msg, b.in_sig, b.in_sigf, b.in_val, b.in_rx, b.crc,
        )  # fmt: skip
        st_res[j] = r
        if r == e2e.OK or r == e2e.OKSOMELOST:
            c[C_FRAMES_TAKEN] += 1
            if m < N_IN:
                c[C_AGE + m] = 0
    babbled = False
    for m in range(N_IN):
        if c[C_RX_THIS_CYCLE + m] > cfg[G_MAX_RX_PER_CYCLE]:
            babbled = True
    if babbled:
        c[C_BABBLING_CYCLES] += 1


@kernel
def _observe(in_val, io, x, u, p, y, c, cfg) -> None:
    for k in range(4):
        u[ob.OMEGA + k] = in_val[io[I_WS + k]]
    u[ob.AX] = in_val[io[I_AX]]
    u[ob.AY] = in_val[io[I_AY]]
    u[ob.YAW_RATE] = in_val[io[I_YAW]]
    steering_to_road_wheel(in_val[io[I_SWA]], p, u)
    if c[C_OBSERVER_RUN] == 0:
        observer_init(x, p, mean_wheel_speed(u, p))
    else:
        # spikes and inconsistent wheels: replaced in u before any mode sees them
        check_wheels(u, x, p, c, cfg)
    _step(x, u, p, y, cfg, False)
    c[C_OBSERVER_RUN] += 1
    _guard(x, u, p, c, cfg)
    check_offsets(u, x, p, y, c, cfg, np.int64(cfg[G_MODE]))
    check_consistency(u, x, p, y, c)


@kernel
def _step(x, u, p, y, cfg, coast: bool) -> None:
    """One 10 ms cycle of the configured observer mode on the held inputs u."""
    mode = np.int64(cfg[G_MODE])
    if mode == ob.MODE_EKF:
        ekf_cycle(x, u, p, y, coast)
    else:
        observer_substeps(x, u, p, cfg[G_DT], np.int64(cfg[G_SUBSTEPS]), mode, y)


@kernel
def _hold_valid(mask, in_val, io, u, p) -> None:
    """Through an outage, u keeps the last valid wheel speeds (as the last all-valid cycle
    left them) but takes the IMU and the steering of this cycle where those are still valid:
    a held gyro would otherwise turn into the yaw angle (and a held steering into the yaw
    rate)."""
    if (mask >> IN_IMU) & 1:
        u[ob.AX] = in_val[io[I_AX]]
        u[ob.AY] = in_val[io[I_AY]]
        u[ob.YAW_RATE] = in_val[io[I_YAW]]
    if (mask >> IN_SAS) & 1:
        steering_to_road_wheel(in_val[io[I_SWA]], p, u)


@kernel
def _coast(mask, in_val, io, x, u, p, y, c, cfg) -> None:
    """Observer steps on the inputs ``_hold_valid`` leaves in u."""
    _hold_valid(mask, in_val, io, u, p)
    _step(x, u, p, y, cfg, True)
    c[C_COASTED] += 1
    _guard(x, u, p, c, cfg)


@kernel
def _through_freeze(mask, in_val, io, x, u, p, y, cfg) -> None:
    """Frozen, with the IMU valid: the yaw angle goes on with the gyro (the ekf mode's minus
    its learnt offset), so that an outage of the wheel speeds or the steering does not cost
    the vehicle's turn meanwhile (measured: 10.7 deg after a 0.6 s freeze in a turn); in
    the ekf mode its body filters and loads go on too (``ekf_start.ekf_freeze``)."""
    if not (mask >> IN_IMU) & 1:
        return
    _hold_valid(mask, in_val, io, u, p)
    if np.int64(cfg[G_MODE]) == ob.MODE_EKF:
        ekf_freeze(x, u, p, y)
    else:
        x[ob.PSI] += cfg[G_PERIOD_NS] * 1e-9 * u[ob.YAW_RATE]


@kernel
def _resync(in_val, io, x, p, c) -> None:
    """After the observer was frozen: speed states from the measurements again.

    Departure from the paper: its observer does not correct Vx, Vy, r (G_X = 0), so after
    a freeze they keep the values of the outage's start; a vehicle braking at 8 m/s^2 is
    4 m/s off after 0.5 s, and the slip dynamics pull that in only slowly. The wheel-speed
    estimates take the measured ones, Vx their mean times the rolling radius (free
    rolling) and r the measured yaw rate; Vy, the forces and T^ keep their values (the
    high-gain loop re-converges T^ within ~5 / theta once the speeds are right).
    """
    vx = 0.0
    for k in range(4):
        w = in_val[io[I_WS + k]]
        x[ob.W + k] = w
        vx += 0.25 * w * p[P_RR + k]
    x[ob.VX] = vx
    x[ob.R] = in_val[io[I_YAW]]
    # the ekf mode restarts from the measurements of this cycle (its offsets are kept)
    x[XAUX + A_STARTED] = 0.0
    c[C_FROZEN] = 0
    c[C_RESYNCS] += 1


@kernel
def _guard(x, u, p, c, cfg) -> None:
    finite = True
    for i in range(ob.N_STATE):
        if not math.isfinite(x[i]):
            finite = False
    if not finite:  # cannot happen with the guarded model; never let it reach the bus
        c[C_NONFINITE] += 1
        observer_init(x, p, mean_wheel_speed(u, p))
        c[C_RECOVERY_LEFT] = np.int64(cfg[G_RECOVERY_CYCLES])


@kernel
def ecu_cycle(now_ns, n, b) -> int:
    """One ECU cycle (module docstring) at ``now_ns`` [ns] over ``n`` staged frames, on the
    arrays of the bundle ``b`` (an ``ecu.runtime.bundled.CycleArrays``: one argument, so that
    the call from Python wraps no array, and an array added to the bundle touches
    ``CYCLE_FIELDS`` and the kernel that reads it only); returns the number of output frames
    encoded."""
    in_val, in_rx, io, x, u, p, y, c, cfg = b.in_val, b.in_rx, b.io, b.x, b.u, b.p, b.y, b.c, b.cfg
    out_msg, out_sig, out_sigf, out_val = b.out_msg, b.out_sig, b.out_sigf, b.out_val
    out_bytes, out_ctr, out_sat, crc = b.out_bytes, b.out_ctr, b.out_sat, b.crc
    cyc = c[C_CYCLES]
    if cyc > 0:
        step = now_ns - c[C_LAST_NOW_NS]
        if step <= 0 or step > 5 * cfg[G_PERIOD_NS]:
            c[C_TIME_JUMPS] += 1
    c[C_LAST_NOW_NS] = now_ns
    window = np.int64(cfg[G_WINDOW_CYCLES])
    if cyc % window == 0:
        c[C_WORST_STEP_PREV_NS] = c[C_WORST_STEP_NS]
        c[C_WORST_STEP_NS] = 0
    if c[C_LAST_STEP_NS] > c[C_WORST_STEP_NS]:
        c[C_WORST_STEP_NS] = c[C_LAST_STEP_NS]
    for m in range(N_IN):
        if c[C_AGE + m] < 1_000_000_000:
            c[C_AGE + m] += 1
        c[C_RX_THIS_CYCLE + m] = 0
    _receive(n, b, now_ns)
    mask = validate_inputs(in_val, in_rx, io, c, cfg)
    if mask == ALL_VALID:
        if c[C_FROZEN] > 0:
            _resync(in_val, io, x, p, c)
        if c[C_COAST_LEFT] < np.int64(cfg[G_COAST_CYCLES]):
            reprime(x)  # the last cycle(s) coasted or froze: the monitors start afresh
        _observe(in_val, io, x, u, p, y, c, cfg)
        c[C_COAST_LEFT] = np.int64(cfg[G_COAST_CYCLES])
        if c[C_RECOVERY_LEFT] > 0:
            c[C_RECOVERY_LEFT] -= 1
    elif c[C_OBSERVER_RUN] > 0:
        # Departure from a plain freeze: through a short outage the observer coasts on
        # the last valid inputs (a zero-order hold, as during the 3-cycle timeout), so
        # that its states keep pace with the vehicle. Frozen, the speeds (which the
        # paper's observer does not correct, G_X = 0) lag by the outage and were still
        # up to 0.25 m/s off when the estimates turned valid again (the fault soak).
        if c[C_COAST_LEFT] > 0:
            _coast(mask, in_val, io, x, u, p, y, c, cfg)
            c[C_COAST_LEFT] -= 1
        else:
            c[C_FROZEN] += 1
            _through_freeze(mask, in_val, io, x, u, p, y, cfg)
        c[C_RECOVERY_LEFT] = np.int64(cfg[G_RECOVERY_CYCLES])
    publish(mask, in_val, io, x, y, p, out_val, c, cfg)
    status = io[O_STATUS_MSG]
    n_sat = 0
    for mi in range(out_msg.shape[0]):
        if mi != status:
            n_sat += kernels.encode_frame(
                mi, out_val, out_bytes[mi], out_ctr, out_msg, out_sig, out_sigf, out_sat, crc
            )
            check_round_trip(mi, out_val, out_bytes, out_msg, out_sig, out_sigf, c)
    c[C_SATURATIONS] += n_sat
    out_val[io[O_SAT]] = 1.0 if n_sat > 0 else 0.0
    kernels.encode_frame(
        status, out_val, out_bytes[status], out_ctr, out_msg, out_sig, out_sigf, out_sat, crc
    )
    c[C_CYCLES] = cyc + 1
    return out_msg.shape[0]


# the entry point ``ObserverEcu.compute`` calls (the name it has always had)
run_cycle = ecu_cycle
