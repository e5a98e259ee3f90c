"""The replay's cycles compiled: a log's frames staged, the ECU cycle run, its outputs kept.

Both kernels run the cycles ``k0 .. k0 + n - 1`` of one segment (``t_k = k P``, P = 10 ms)
on the ECU's bundle ``b`` (``ecu.runtime.bundled``) and call its compiled cycle
(``ecu.runtime.cycle.ecu_cycle``, what ``ObserverEcu.compute`` calls) once a cycle, exactly
as ``tools.replay.runner`` does from Python: the same frames staged in the same order, then
the cycle's outputs copied into row ``r`` of the block's buffers (``Rows``: output values,
TX bytes, the decoded inputs ``in_slots``, the stated 1-sigma ``sig_slots``, valid).
They stop when the rows are full and return the cycles run.

``own_cycles``: a log of our bus. Cycle j takes the frames ``starts[j] .. starts[j+1] - 1``
(not the ECU's own outputs: the caller leaves those out) as ``RxStage.put`` stages them (an
error frame counted, not staged; a 29-bit, remote or FD frame staged with ID -1; a full
stage counted and the rest of the cycle's frames dropped), then decodes the cycle's truth
frames with the truth codec (``ecu.com.kernels.decode_frame``, as ``truth.TruthScore``)
and keeps the held truth ``t_slots``.

``foreign_cycles``: another car's log. Each frame (its stream ``fstream``) is decoded by
every mapped source of its stream (``decode.field_table``: the bits of each signal, summed,
then ``factor x + bias``) when it has the bytes the source needs (else counted as
undecodable for an input); the held value of a source is its latest frame's. A message of
ours is sent in a cycle when one of its inputs got a frame in it and all have a value
(``convert.ForeignConverter``), encoded with our input codec (``ecu.com.kernels.encode_frame``:
the same values array, counters and saturation counts as ``Codec.encode``).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.ecu.com.kernels import decode_frame, encode_frame, extract_raw
from vecu.ecu.runtime.cycle import ecu_cycle
from vecu.ecu.runtime.slots import C_ERROR_FRAMES, C_OUTPUTS_VALID, C_STAGE_OVERFLOW

P = 10_000_000  # [ns] the ECU's cycle (ecu.runtime.clock.ECU_CYCLE_NS)
EXTENDED, ERROR, REMOTE, FD = 1, 2, 4, 8  # frameblock's flags
# counts of a call (``tally``): frames staged, stage overflows, FD frames staged, truth
# frames decoded, frames used by a source, frames too short for an input's source
T_FED, T_OVERFLOW, T_FD, T_TRUTH, T_USED, T_UNDECODABLE = range(6)
N_TALLY = 6
# field table columns (decode.field_table)
F_SHIFT, F_LENGTH, F_BIG, F_SIGNED, F_FLOAT = range(5)


@kernel
def _record(b, r, vals, tx, ins, sig, valid, in_slots, sig_slots) -> None:
    """Row ``r`` of the block: what ``Replayer._after`` keeps of a cycle."""
    vals[r, :] = b.out_val
    tx[r] = b.out_bytes
    for i in range(in_slots.size):
        ins[r, i] = b.in_val[in_slots[i]]
    for i in range(sig_slots.size):
        sig[r, i] = b.y[sig_slots[i]]
    valid[r] = b.c[C_OUTPUTS_VALID]


@kernel
def own_cycles(k0, n, starts, fid, flags, length, data, b, cap, r0, vals, tx, ins, sig, valid,
               in_slots, sig_slots, tr_id2msg, tr_msg, tr_sig, tr_sigf, tr_val, tr_rx, crc,
               t_slots, truth, tally) -> int:  # fmt: skip
    """Cycles ``k0 .. k0 + n - 1`` of an own log into rows ``r0 ..`` (see the docstring)."""
    st_ids, st_len, st_data, c = b.st_ids, b.st_len, b.st_data, b.c
    rows = vals.shape[0]
    j = 0
    while j < n and r0 + j < rows:
        ns, errors = 0, 0
        for f in range(starts[j], starts[j + 1]):
            fl = flags[f]
            if fl & ERROR:
                errors += 1
                continue
            if ns >= cap:
                c[C_STAGE_OVERFLOW] += 1
                tally[T_OVERFLOW] += 1
                break
            st_ids[ns] = -1 if fl & (EXTENDED | REMOTE | FD) else fid[f]
            if fl & FD:
                tally[T_FD] += 1
            st_len[ns] = length[f]
            for i in range(min(length[f], 8)):
                st_data[8 * ns + i] = data[8 * f + i]
            ns += 1
        c[C_ERROR_FRAMES] += errors
        ecu_cycle((k0 + j) * P, ns, b)
        tally[T_FED] += starts[j + 1] - starts[j]
        for f in range(starts[j], starts[j + 1]):  # the truth frames of the cycle
            if flags[f] & EXTENDED or fid[f] < 0 or fid[f] >= tr_id2msg.size:
                continue
            mi = tr_id2msg[fid[f]]
            if mi >= 0:
                decode_frame(mi, data, 8 * f, length[f], 0, tr_msg, tr_sig, tr_sigf, tr_val,
                             tr_rx, crc)  # fmt: skip
                tally[T_TRUTH] += 1
        for i in range(t_slots.size):
            truth[r0 + j, i] = tr_val[t_slots[i]]
        _record(b, r0 + j, vals, tx, ins, sig, valid, in_slots, sig_slots)
        j += 1
    return j


@kernel
def _field(word_le, word_be, ft, ff, k, scratch, as_f64, as_f32) -> float:
    """Physical value of field ``k`` (``decode.SignalField.decode`` for one frame)."""
    word = word_be if ft[k, F_BIG] else word_le
    n = ft[k, F_LENGTH]
    if n < 64:
        mask = (np.uint64(1) << np.uint64(n)) - np.uint64(1)
        raw = (word >> np.uint64(ft[k, F_SHIFT])) & mask
    else:
        raw = word
    if ft[k, F_FLOAT]:
        scratch[0] = raw
        phys = np.float64(as_f32[0]) if n == 32 else as_f64[0]
    elif ft[k, F_SIGNED] and n < 64:
        phys = np.float64(extract_raw(raw, 0, n, 1))
    elif ft[k, F_SIGNED]:
        scratch[0] = raw
        phys = np.float64(scratch.view(np.int64)[0])
    else:
        phys = np.float64(raw)
    return phys * ff[k, 0] + ff[k, 1]


@kernel
def _decode(f, fstream, flen, data, src, sff, ft, ff, held, fresh, n_in, scratch, as_f64,
            as_f32, tally) -> None:  # fmt: skip
    """Frame ``f`` through every source of its stream: held values and freshness."""
    le = np.uint64(0)
    be = np.uint64(0)
    for i in range(8):
        byte = np.uint64(data[8 * f + i])
        le |= byte << np.uint64(8 * i)
        be |= byte << np.uint64(8 * (7 - i))
    used = False
    for i in range(src.shape[0]):
        if src[i, 0] != fstream[f]:
            continue
        if flen[f] < src[i, 1]:
            if i < n_in:
                tally[T_UNDECODABLE] += 1
            continue
        x = 0.0
        for k in range(src[i, 2], src[i, 2] + src[i, 3]):
            x += _field(le, be, ft, ff, k, scratch, as_f64, as_f32)
        held[i] = sff[i, 0] * x + sff[i, 1]
        fresh[i] = True
        used = True
    if used:
        tally[T_USED] += 1


@kernel
def decode_frames(fstream, flen, data, src, sff, ft, ff, out, scratch, as_f64, as_f32,
                  tally) -> None:  # fmt: skip
    """Each frame's value of every source (``out[f, i]``, NaN: not its stream or too
    short): the decoding ``foreign_cycles`` does, frame by frame (for a look, a test)."""
    fresh = np.zeros(src.shape[0], np.bool_)
    for f in range(fstream.size):
        out[f, :] = np.nan
        _decode(f, fstream, flen, data, src, sff, ft, ff, out[f], fresh, 0, scratch, as_f64,
                as_f32, tally)  # fmt: skip


@kernel
def foreign_cycles(k0, n, starts, fstream, flen, data, src, sff, ft, ff, held, fresh, n_in,
                   msgs, slots, in_ctr, in_sat, b, r0, vals, tx, ins, sig, valid, in_slots,
                   sig_slots, refs, scratch, as_f64, as_f32, tally) -> int:  # fmt: skip
    """Cycles ``k0 .. k0 + n - 1`` of a foreign log into rows ``r0 ..`` (see the docstring).

    ``src`` per source: stream, bytes needed, first field, fields; ``sff``: factor, bias;
    ``msgs`` per message of ours: codec index, frame ID, first slot row, slot rows,
    first quality row, quality rows; ``slots`` rows: input, codec slot, wheel (abs)."""
    in_val, in_msg, in_sig, in_sigf = b.in_val, b.in_msg, b.in_sig, b.in_sigf
    st_ids, st_len, st_data = b.st_ids, b.st_len, b.st_data
    rows = vals.shape[0]
    j = 0
    while j < n and r0 + j < rows:
        fresh[:] = False
        for f in range(starts[j], starts[j + 1]):
            _decode(f, fstream, flen, data, src, sff, ft, ff, held, fresh, n_in, scratch,
                    as_f64, as_f32, tally)  # fmt: skip
        ns = 0
        for m in range(msgs.shape[0]):
            send, ok = False, True
            for q in range(msgs[m, 2], msgs[m, 2] + msgs[m, 3]):
                send = send or fresh[slots[q, 0]]
                ok = ok and math.isfinite(held[slots[q, 0]])
            if not (send and ok):
                continue
            for q in range(msgs[m, 2], msgs[m, 2] + msgs[m, 3]):
                v = held[slots[q, 0]]
                in_val[slots[q, 1]] = abs(v) if slots[q, 2] else v
            for q in range(msgs[m, 4], msgs[m, 4] + msgs[m, 5]):
                in_val[slots[q, 1]] = 0.0
            mi = msgs[m, 0]
            encode_frame(mi, in_val, st_data[8 * ns : 8 * ns + 8], in_ctr, in_msg, in_sig,
                         in_sigf, in_sat, b.crc)  # fmt: skip
            st_ids[ns] = msgs[m, 1]
            st_len[ns] = in_msg[mi, 1]
            ns += 1
        ecu_cycle((k0 + j) * P, ns, b)
        tally[T_FED] += ns
        for i in range(n_in, held.size):
            refs[r0 + j, i - n_in] = held[i]
        _record(b, r0 + j, vals, tx, ins, sig, valid, in_slots, sig_slots)
        j += 1
    return j
