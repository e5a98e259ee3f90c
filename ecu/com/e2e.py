"""E2E protection in the style of AUTOSAR Profile 11 (Data ID mode BOTH) and the E2E state machine.

Header (every frame of every vecu DBC):
    byte 0            CRC-8 (``crc.e2e_crc``: poly 0x1D, init 0x00, no final XOR) over
                      [Data ID low, Data ID high] + data[1:]
    byte 1, bits 0-3  alive counter 0..14, +1 per transmission, 14 -> 0
    byte 1, bits 4-7  free for the message's own signals

Check verdict per received frame (``check_frame``), with d = (counter - last) mod 15:
    ERROR          CRC mismatch or counter 15 (not a legal value)
    REPEATED       d == 0
    OK             d == 1, or the first frame after NODATA (there is no previous counter)
    OKSOMELOST     2 <= d <= MAX_DELTA_COUNTER
    WRONGSEQUENCE  d > MAX_DELTA_COUNTER (a jump: too many lost, or a replayed/foreign frame)

Only OK and OKSOMELOST frames update the receiver's data. The last counter follows
every frame whose CRC holds and whose counter moved (OK, OKSOMELOST, WRONGSEQUENCE), so
a receiver resynchronises after a gap: the first frame after it is WRONGSEQUENCE (data
not taken), the next is OK. ERROR and REPEATED frames change nothing but the counters.

State machine (``sm_update``), one per received message, fed with every frame's verdict: AUTOSAR's
E2E_SMCheck (SWS E2E Library / PRS E2E Protocol, the form with transitToInvalidExtended =
false, i.e. no NODATA -> INVALID; ClearToInvalid = false; one window size, WINDOW, for the
states INIT, VALID and INVALID, so E2E_SMClearRemainingStatus never clears anything). The
window holds the last WINDOW verdicts (bit histories in int64 slots; no allocation); "ok" and
"err" are counted over it after the new verdict is added:
    NODATA  -> INIT     on the first verdict that is not an error. The window starts empty
                        there and that verdict is not added to it: errors received before
                        the first good frame never count (AUTOSAR: NODATA adds no status, or,
                        from R20-11, clears the window on leaving NODATA). An error leaves
                        the state NODATA and the window empty.
    INIT    -> VALID    ok >= MIN_OK_INIT and err <= MAX_ERR_INIT
    INIT    -> INVALID  err > MAX_ERR_INIT
    VALID   -> INVALID  unless err <= MAX_ERR_VALID and ok >= MIN_OK_VALID (window kept)
    INVALID -> VALID    ok >= MIN_OK_INVALID and err <= MAX_ERR_INVALID
With MIN_OK_INIT = 1 a clean start is VALID on the second frame (the first leaves NODATA,
the second, whose counter follows it, is the one OK INIT asks for); ERROR, ERROR, OK, OK is
VALID on the fourth frame, two good frames after the errors.

"ok" counts OK and OKSOMELOST (AUTOSAR's E2E_P_OK, Profile 11's mapping); REPEATED counts as
neither (no new data; it only keeps an OK out of the window). Two deliberate departures
from AUTOSAR, where the status counts as neither:
  * WRONGSEQUENCE counts as an error. A counter that jumps is a second transmitter on the ID,
    a replay or a long loss; counting it makes two jumps within the window invalidate at
    once (AUTOSAR would wait until the window holds no OK), and a single jump after a gap
    is still tolerated (MAX_ERR_VALID = 1).
  * A frame whose E2E check is OK but whose value is outside the DBC range (REJECT_RANGE of
    ``kernels.decode_frame``) is fed to the state machine as ERROR: its data is not used,
    so it must not count as a good frame.
Timeouts are judged by the runtime from the receive age (there is no NONEWDATA verdict).
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com.crc import CRC8_TABLE, e2e_crc

# check verdicts
OK = 0
REPEATED = 1
WRONGSEQUENCE = 2
OKSOMELOST = 3
ERROR = 4
VERDICT_NAMES = ("OK", "REPEATED", "WRONGSEQUENCE", "OKSOMELOST", "ERROR")

# state-machine states
NODATA = 0
INIT = 1
VALID = 2
INVALID = 3
STATE_NAMES = ("NODATA", "INIT", "VALID", "INVALID")

COUNTER_MODULO = 15  # counter 0..14
MAX_DELTA_COUNTER = 3  # up to two lost frames in a row still OKSOMELOST
WINDOW = 6  # verdicts the state machine looks at (WindowSizeInit/Valid/Invalid)
MIN_OK_INIT = 1  # MinOkStateInit: the first frame only leaves NODATA (see the docstring)
MAX_ERR_INIT = 1
MIN_OK_VALID = 1
MAX_ERR_VALID = 1
MIN_OK_INVALID = 3
MAX_ERR_INVALID = 0

# Per-message receiver state: one int64 row per message (``new_rx_state``).
RX_LAST_COUNTER = 0  # last accepted counter, -1 before the first
RX_SM_STATE = 1  # NODATA / INIT / VALID / INVALID
RX_OK_HIST = 2  # bit history of ok verdicts (bit 0 = newest)
RX_ERR_HIST = 3  # bit history of err verdicts
RX_HIST_LEN = 4  # verdicts in the window so far
RX_LAST_OK_NS = 5  # receive time of the last accepted frame [ns], -1 before the first
RX_N_OK = 6  # verdict counters (cumulative)
RX_N_REPEATED = 7
RX_N_WRONGSEQUENCE = 8
RX_N_OKSOMELOST = 9
RX_N_ERROR = 10
RX_N_BAD_LENGTH = 11  # frames of the expected ID with the wrong length
RX_N_OUT_OF_RANGE = 12  # E2E-valid frames rejected for a value outside the DBC range
RX_N_INVALID_VALUE = 13  # signals received with their invalid raw value
RX_N_ACCEPTED = 14  # frames whose data was taken
N_RX = 15


def new_rx_state(n_messages: int) -> np.ndarray:
    """Receiver state rows for ``n_messages`` messages, in NODATA."""
    st = np.zeros((n_messages, N_RX), dtype=np.int64)
    st[:, RX_LAST_COUNTER] = -1
    st[:, RX_LAST_OK_NS] = -1
    return st


@kernel
def protect(data: np.ndarray, length: int, data_id: int, counter: int, table: np.ndarray) -> None:
    """Write the counter into byte 1 (low nibble) and then the CRC into byte 0."""
    data[1] = (data[1] & 0xF0) | (counter & 0x0F)
    data[0] = e2e_crc(data_id, data, 0, length, table)


@kernel
def check_frame(
    data: np.ndarray, offset: int, length: int, data_id: int, last_counter: int, table: np.ndarray
) -> int:
    """Classify the frame ``data[offset:offset+length]`` (see the module docstring).

    Pure: changes nothing.
    """
    if length < 2 or e2e_crc(data_id, data, offset, length, table) != data[offset]:
        return ERROR
    counter = data[offset + 1] & 0x0F
    if counter >= COUNTER_MODULO:
        return ERROR
    if last_counter < 0:
        return OK
    delta = (counter - last_counter) % COUNTER_MODULO
    if delta == 0:
        return REPEATED
    if delta == 1:
        return OK
    if delta <= MAX_DELTA_COUNTER:
        return OKSOMELOST
    return WRONGSEQUENCE


@kernel
def _popcount(v: int) -> int:
    n = 0
    while v:
        n += v & 1
        v >>= 1
    return n


@kernel
def sm_is_error(verdict: int) -> bool:
    """Verdicts the state machine counts as errors (ERROR and, deliberately, WRONGSEQUENCE)."""
    return verdict == ERROR or verdict == WRONGSEQUENCE


@kernel
def sm_update(rx: np.ndarray, verdict: int) -> int:
    """E2E_SMCheck: feed one verdict into the state machine of one message row ``rx``;
    returns the new state (see the module docstring)."""
    state = rx[RX_SM_STATE]
    if state == NODATA:
        if not sm_is_error(verdict):
            state = INIT
            rx[RX_OK_HIST] = 0  # the window starts empty; this verdict is not added
            rx[RX_ERR_HIST] = 0
            rx[RX_HIST_LEN] = 0
        rx[RX_SM_STATE] = state
        return state
    # E2E_SMAddStatus: the verdict enters the window, the oldest leaves it
    mask = (1 << WINDOW) - 1
    is_ok = 1 if (verdict == OK or verdict == OKSOMELOST) else 0
    is_err = 1 if sm_is_error(verdict) else 0
    rx[RX_OK_HIST] = ((rx[RX_OK_HIST] << 1) | is_ok) & mask
    rx[RX_ERR_HIST] = ((rx[RX_ERR_HIST] << 1) | is_err) & mask
    if rx[RX_HIST_LEN] < WINDOW:
        rx[RX_HIST_LEN] += 1
    ok = _popcount(rx[RX_OK_HIST])
    err = _popcount(rx[RX_ERR_HIST])
    if state == INIT:
        if err <= MAX_ERR_INIT and ok >= MIN_OK_INIT:
            state = VALID
        elif err > MAX_ERR_INIT:
            state = INVALID
    elif state == VALID:
        if not (err <= MAX_ERR_VALID and ok >= MIN_OK_VALID):
            state = INVALID
    elif ok >= MIN_OK_INVALID and err <= MAX_ERR_INVALID:
        state = VALID
    rx[RX_SM_STATE] = state
    return state


@kernel
def count_verdict(rx: np.ndarray, verdict: int) -> None:
    """Add one verdict to the cumulative counters of a message row."""
    if verdict == OK:
        rx[RX_N_OK] += 1
    elif verdict == REPEATED:
        rx[RX_N_REPEATED] += 1
    elif verdict == WRONGSEQUENCE:
        rx[RX_N_WRONGSEQUENCE] += 1
    elif verdict == OKSOMELOST:
        rx[RX_N_OKSOMELOST] += 1
    else:
        rx[RX_N_ERROR] += 1


def protect_bytes(data: bytes | bytearray, data_id: int, counter: int) -> bytes:
    """Slow path for tools and tests: return ``data`` with a fresh E2E header."""
    arr = np.frombuffer(bytes(data), dtype=np.uint8).copy()
    protect(arr, arr.size, data_id, counter, CRC8_TABLE)
    return arr.tobytes()


def check_bytes(data: bytes | bytearray, data_id: int, last_counter: int = -1) -> int:
    """Slow path for tools and tests: the verdict for one frame."""
    arr = np.frombuffer(bytes(data), dtype=np.uint8)
    return int(check_frame(arr, 0, arr.size, data_id, last_counter, CRC8_TABLE))
