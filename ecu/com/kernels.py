"""Allocation-free codec kernels over the tables of ``ecu.com.layout``.

Bit numbering is the DBC's little-endian (Intel) one: bit k of the frame is bit
k % 8 of byte k // 8, and a signal with start bit s and length n is
``(word >> s) & (2**n - 1)`` of the frame read as a little-endian 64-bit word.

Decode (``decode_frame``), the receive path of one frame, in this order:
    1. ID and length must be the DBC's                       else REJECT_LENGTH
    2. E2E check (``e2e.check_frame``)                        else the verdict
       (WRONGSEQUENCE still resynchronises the counter: the next frame is OK again)
    3. every raw value inside its DBC range                   else REJECT_RANGE
    4. physical = raw * scale + offset; the invalid raw gives NaN
The E2E state machine (``e2e.sm_update``) gets one verdict per frame of an E2E message,
after the checks: the check's verdict, or ERROR for a frame rejected at step 3 (its data is
not used, so it does not count as good). A frame is taken (values written, counter and age
updated) only after all checks pass, so a rejected frame changes nothing but counters and
the state machine's window.

Encode (``encode_frame``): raw = floor((phys - offset) / scale + 0.5) (round half
up), saturated at the DBC range and counted (never wrapped); NaN or a flagged
invalid value gives the invalid raw; then the E2E counter and CRC.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com import e2e
from vecu.ecu.com.layout import (
    F_OFFSET,
    F_SCALE,
    KIND_COUNTER,
    KIND_CRC,
    KIND_DATA,
    M_DATA_ID,
    M_E2E,
    M_FIRST_SIG,
    M_LENGTH,
    M_N_SIG,
    S_HAS_INVALID,
    S_INVALID,
    S_KIND,
    S_LENGTH,
    S_RAW_MAX,
    S_RAW_MIN,
    S_SIGNED,
    S_START,
)

REJECT_LENGTH = 5
REJECT_RANGE = 6
REJECT_UNKNOWN_ID = 7
REJECT_BABBLING = 8  # set by the ECU cycle: more frames of one input in a cycle than allowed
RESULT_NAMES = (*e2e.VERDICT_NAMES, "BAD_LENGTH", "OUT_OF_RANGE", "UNKNOWN_ID", "BABBLING")


@kernel
def load_word(data: np.ndarray, offset: int, length: int) -> np.uint64:
    """The frame's bytes ``data[offset:offset+length]`` as a little-endian 64-bit word."""
    w = np.uint64(0)
    for i in range(length):
        w |= np.uint64(data[offset + i]) << np.uint64(8 * i)
    return w


@kernel
def extract_raw(word: np.uint64, start: int, length: int, signed: int) -> int:
    """Raw integer of one signal of ``word`` (two's complement when signed)."""
    if length >= 64:
        v = np.int64(word)
        return v
    mask = (np.uint64(1) << np.uint64(length)) - np.uint64(1)
    u = np.int64((word >> np.uint64(start)) & mask)
    if signed != 0 and u >= (np.int64(1) << np.int64(length - 1)):
        u -= np.int64(1) << np.int64(length)
    return u


@kernel
def decode_frame(
    mi: int,
    data: np.ndarray,
    offset: int,
    length: int,
    t_ns: int,
    msg_i: np.ndarray,
    sig_i: np.ndarray,
    sig_f: np.ndarray,
    values: np.ndarray,
    rx: np.ndarray,
    table: np.ndarray,
) -> int:
    """Receive one frame of message ``mi`` from ``data[offset:offset+length]``.

    Returns an E2E verdict (``e2e.OK`` ... ``e2e.ERROR``) or REJECT_LENGTH / REJECT_RANGE.
    ``values`` (physical, one slot per signal) and ``rx[mi]`` change only when taken.
    """
    row = rx[mi]
    if length != msg_i[mi, M_LENGTH]:
        row[e2e.RX_N_BAD_LENGTH] += 1
        return REJECT_LENGTH
    verdict = e2e.OK
    if msg_i[mi, M_E2E] != 0:
        verdict = e2e.check_frame(
            data, offset, length, msg_i[mi, M_DATA_ID], row[e2e.RX_LAST_COUNTER], table
        )
        e2e.count_verdict(row, verdict)
        if verdict == e2e.WRONGSEQUENCE:
            # a genuine frame (its CRC holds) after a jump: resynchronise the counter, as
            # AUTOSAR E2E does, but do not take its data
            row[e2e.RX_LAST_COUNTER] = data[offset + 1] & 0x0F
        if verdict != e2e.OK and verdict != e2e.OKSOMELOST:
            e2e.sm_update(row, verdict)
            return verdict
    else:
        row[e2e.RX_N_OK] += 1
    word = load_word(data, offset, length)
    first = msg_i[mi, M_FIRST_SIG]
    n = msg_i[mi, M_N_SIG]
    for k in range(first, first + n):
        raw = extract_raw(word, sig_i[k, S_START], sig_i[k, S_LENGTH], sig_i[k, S_SIGNED])
        if sig_i[k, S_HAS_INVALID] != 0 and raw == sig_i[k, S_INVALID]:
            continue
        if raw < sig_i[k, S_RAW_MIN] or raw > sig_i[k, S_RAW_MAX]:
            row[e2e.RX_N_OUT_OF_RANGE] += 1
            if msg_i[mi, M_E2E] != 0:
                row[e2e.RX_LAST_COUNTER] = data[offset + 1] & 0x0F
                e2e.sm_update(row, e2e.ERROR)  # not used, so not a good frame
            return REJECT_RANGE
    # every check passed: take the frame
    for k in range(first, first + n):
        raw = extract_raw(word, sig_i[k, S_START], sig_i[k, S_LENGTH], sig_i[k, S_SIGNED])
        if sig_i[k, S_HAS_INVALID] != 0 and raw == sig_i[k, S_INVALID]:
            values[k] = np.nan
            row[e2e.RX_N_INVALID_VALUE] += 1
        else:
            values[k] = raw * sig_f[k, F_SCALE] + sig_f[k, F_OFFSET]
    if msg_i[mi, M_E2E] != 0:
        row[e2e.RX_LAST_COUNTER] = data[offset + 1] & 0x0F
        e2e.sm_update(row, verdict)
    row[e2e.RX_LAST_OK_NS] = t_ns
    row[e2e.RX_N_ACCEPTED] += 1
    return verdict


@kernel
def quantize(phys: float, k: int, sig_i: np.ndarray, sig_f: np.ndarray) -> tuple[int, int]:
    """(raw, saturated) for physical value ``phys`` of signal ``k``; NaN -> invalid raw."""
    if math.isnan(phys):
        if sig_i[k, S_HAS_INVALID] != 0:
            return sig_i[k, S_INVALID], 0
        return sig_i[k, S_RAW_MIN], 1
    x = (phys - sig_f[k, F_OFFSET]) / sig_f[k, F_SCALE]
    lo = sig_i[k, S_RAW_MIN]
    hi = sig_i[k, S_RAW_MAX]
    if x < lo - 0.5:
        return lo, 1
    if x >= hi + 0.5:
        return hi, 1
    raw = np.int64(math.floor(x + 0.5))
    if raw < lo:
        return lo, 0
    if raw > hi:
        return hi, 0
    return raw, 0


@kernel
def encode_frame(
    mi: int,
    values: np.ndarray,
    out: np.ndarray,
    tx_counter: np.ndarray,
    msg_i: np.ndarray,
    sig_i: np.ndarray,
    sig_f: np.ndarray,
    saturations: np.ndarray,
    table: np.ndarray,
) -> int:
    """Encode message ``mi`` from ``values`` into ``out`` (length bytes).

    Uses and then advances the E2E counter ``tx_counter[mi]``; returns how many
    signals were saturated.
    """
    length = msg_i[mi, M_LENGTH]
    counter = tx_counter[mi]
    tx_counter[mi] = (counter + 1) % e2e.COUNTER_MODULO
    word = np.uint64(0)
    n_sat = 0
    first = msg_i[mi, M_FIRST_SIG]
    for k in range(first, first + msg_i[mi, M_N_SIG]):
        if sig_i[k, S_KIND] != KIND_DATA:
            continue
        raw, sat = quantize(values[k], k, sig_i, sig_f)
        if sat != 0:
            saturations[k] += 1
            n_sat += 1
        n = sig_i[k, S_LENGTH]
        if n >= 64:
            word = np.uint64(raw)
        else:
            mask = (np.uint64(1) << np.uint64(n)) - np.uint64(1)
            word |= (np.uint64(raw) & mask) << np.uint64(sig_i[k, S_START])
    for i in range(length):
        out[i] = np.uint8((word >> np.uint64(8 * i)) & np.uint64(0xFF))
    if msg_i[mi, M_E2E] != 0:
        e2e.protect(out, length, msg_i[mi, M_DATA_ID], counter, table)
        for k in range(first, first + msg_i[mi, M_N_SIG]):
            if sig_i[k, S_KIND] == KIND_COUNTER:
                values[k] = counter
            elif sig_i[k, S_KIND] == KIND_CRC:
                values[k] = out[0]
    return n_sat


@kernel
def decode_batch(
    n: int,
    ids: np.ndarray,
    lengths: np.ndarray,
    data: np.ndarray,
    t_ns: np.ndarray,
    id_to_msg: np.ndarray,
    msg_i: np.ndarray,
    sig_i: np.ndarray,
    sig_f: np.ndarray,
    values: np.ndarray,
    rx: np.ndarray,
    table: np.ndarray,
    results: np.ndarray,
) -> int:
    """Receive ``n`` staged frames (frame j: ``ids[j]``, ``data[8*j:8*j+lengths[j]]``).

    ``ids[j] < 0`` marks a frame that is not a classic data frame with an 11-bit ID.
    ``results[j]`` gets the verdict; returns the number of frames taken.
    """
    taken = 0
    for j in range(n):
        fid = ids[j]
        if fid < 0 or fid >= id_to_msg.size or id_to_msg[fid] < 0:
            results[j] = REJECT_UNKNOWN_ID
            continue
        r = decode_frame(
            id_to_msg[fid], data, 8 * j, lengths[j], t_ns[j], msg_i, sig_i, sig_f, values, rx, table
        )
        results[j] = r
        if r == e2e.OK or r == e2e.OKSOMELOST:
            taken += 1
    return taken


@kernel
def encode_all(
    values: np.ndarray,
    out: np.ndarray,
    tx_counter: np.ndarray,
    msg_i: np.ndarray,
    sig_i: np.ndarray,
    sig_f: np.ndarray,
    saturations: np.ndarray,
    table: np.ndarray,
) -> int:
    """Encode every message of the table into row ``mi`` of ``out``; returns saturations."""
    n_sat = 0
    for mi in range(msg_i.shape[0]):
        n_sat += encode_frame(
            mi, values, out[mi], tx_counter, msg_i, sig_i, sig_f, saturations, table
        )
    return n_sat
