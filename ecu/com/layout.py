"""Codec tables built once, at start-up, from a cantools database.

Every message and signal becomes a row of a small numpy table; the kernels in
``ecu.com.kernels`` read only these tables, never cantools. Signals are limited to
what the fast codec implements: little-endian (Intel) integer signals up to 64 bits,
no multiplexing. Anything else is a ``ConfigError`` naming the signal.

Message table ``msg_i`` (int64, one row per message):
    M_ID, M_LENGTH, M_FIRST_SIG, M_N_SIG, M_DATA_ID, M_CYCLE_NS, M_E2E (1 if it has the header)
Signal table ``sig_i`` (int64): S_START, S_LENGTH, S_SIGNED, S_RAW_MIN, S_RAW_MAX,
    S_INVALID (raw), S_HAS_INVALID, S_KIND (data / CRC / COUNTER)
Signal table ``sig_f`` (float64): F_SCALE, F_OFFSET
Raw bounds come from the DBC [min|max] range, never beyond the field's width, so
encoding saturates at the DBC range and decoding rejects raws outside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vecu.common.errors import ConfigError

M_ID, M_LENGTH, M_FIRST_SIG, M_N_SIG, M_DATA_ID, M_CYCLE_NS, M_E2E = range(7)
N_M = 7
S_START, S_LENGTH, S_SIGNED, S_RAW_MIN, S_RAW_MAX, S_INVALID, S_HAS_INVALID, S_KIND = range(8)
N_S = 8
F_SCALE, F_OFFSET = range(2)
N_F = 2
KIND_DATA, KIND_CRC, KIND_COUNTER = 0, 1, 2
MAX_STD_ID = 0x7FF
MAX_CYCLE_MS = 1_000_000  # [ms] longest GenMsgCycleTime (its nanoseconds stay an int64)
INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class Layout:
    """The tables plus the names that index them."""

    msg_i: np.ndarray
    sig_i: np.ndarray
    sig_f: np.ndarray
    id_to_msg: np.ndarray  # int64[2048]: message index of an 11-bit ID, -1 if not in the DBC
    message_names: tuple[str, ...]
    signal_names: tuple[tuple[str, str], ...]  # (message, signal) per slot
    units: tuple[str, ...]
    comments: tuple[str, ...]


def _width(sig) -> tuple[int, int]:
    """The raws a signal's bits can hold."""
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def _raw_bounds(sig, where: str) -> tuple[int, int]:
    lo, hi = _width(sig)
    scale, offset = float(sig.scale), float(sig.offset)
    if scale == 0:
        raise ConfigError(f"{where} has a scale of 0; give it a non-zero factor in the DBC")
    if not (math.isfinite(scale) and math.isfinite(offset)):
        raise ConfigError(f"{where} has a factor or offset that is not a finite number")
    if hi > INT64_MAX:
        raise ConfigError(f"{where} is an unsigned 64-bit signal; the codec's raws are int64")
    if sig.minimum is not None and sig.maximum is not None:
        a = (float(sig.minimum) - offset) / scale
        b = (float(sig.maximum) - offset) / scale
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ConfigError(
                f"{where} has a range [{sig.minimum}|{sig.maximum}] that is not finite raws"
            )
        rmin, rmax = min(a, b), max(a, b)
        lo = max(lo, math.ceil(rmin - 1e-6))
        hi = min(hi, math.floor(rmax + 1e-6))
    if lo > hi:
        raise ConfigError(f"{where} has an empty range [{sig.minimum}|{sig.maximum}] for its width")
    return lo, hi


def _attr(obj, name: str, default):
    attrs = getattr(getattr(obj, "dbc", None), "attributes", None) or {}
    return attrs[name].value if name in attrs else default


def _whole(value, lo: int, hi: int, what: str) -> int:
    """``value`` (a DBC number) as an integer in [lo, hi], else a ``ConfigError``."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value = int(value)
    if not isinstance(value, int) or not lo <= value <= hi:  # a huge int: no float() of it
        raise ConfigError(f"{what} is {value!r:.40}; it must be an integer in [{lo}, {hi}]")
    return value


def build_layout(db, *, require_cycle_time: bool = True) -> Layout:
    """Tables for every message of the cantools database ``db``."""
    msgs = list(db.messages)
    n_sig = sum(len(m.signals) for m in msgs)
    msg_i = np.zeros((len(msgs), N_M), dtype=np.int64)
    sig_i = np.zeros((n_sig, N_S), dtype=np.int64)
    sig_f = np.zeros((n_sig, N_F), dtype=np.float64)
    id_to_msg = np.full(MAX_STD_ID + 1, -1, dtype=np.int64)
    names, sig_names, units, comments = [], [], [], []
    k = 0
    for mi, m in enumerate(msgs):
        where = f"message {m.name} (0x{m.frame_id:X})"
        if m.is_extended_frame or m.frame_id > MAX_STD_ID:
            raise ConfigError(f"{where} uses a 29-bit ID; the vecu codec handles 11-bit IDs only")
        if m.length > 8:
            raise ConfigError(f"{where} is {m.length} bytes long; classic CAN frames are 8 at most")
        if id_to_msg[m.frame_id] >= 0:
            raise ConfigError(
                f"{where} reuses an ID already given to {names[id_to_msg[m.frame_id]]}"
            )
        cycle = m.cycle_time
        if require_cycle_time and not cycle:
            raise ConfigError(f"{where} has no GenMsgCycleTime attribute; add one in the DBC")
        data_id = _whole(_attr(m, "E2E_DataID", 0), 0, 0xFFFF, f"E2E_DataID of {where}")
        data_id = data_id or m.frame_id
        cycle = _whole(cycle or 0, 0, MAX_CYCLE_MS, f"GenMsgCycleTime of {where} [ms]")
        has_crc = has_ctr = False
        msg_i[mi] = (
            m.frame_id,
            m.length,
            k,
            len(m.signals),
            data_id,
            cycle * 1_000_000,
            0,
        )
        for s in m.signals:
            sw = f"signal {s.name} of {where}"
            if s.byte_order != "little_endian":
                raise ConfigError(f"{sw} is big-endian; the fast codec supports little-endian only")
            if s.is_float or s.multiplexer_ids or s.is_multiplexer:
                raise ConfigError(
                    f"{sw} is a float or multiplexed signal, which the codec does not support"
                )
            if s.start + s.length > 8 * m.length:
                raise ConfigError(f"{sw} runs past the end of the {m.length}-byte frame")
            lo, hi = _raw_bounds(s, sw)
            inv = _attr(s, "InvalidRaw", None)
            if inv is not None:
                inv = _whole(inv, *_width(s), f"InvalidRaw of {sw}")
            kind = KIND_DATA
            if s.name == "CRC" and s.start == 0 and s.length == 8:
                kind, has_crc = KIND_CRC, True
            elif s.name == "COUNTER" and s.start == 8 and s.length == 4:
                kind, has_ctr = KIND_COUNTER, True
            sig_i[k] = (
                s.start,
                s.length,
                int(s.is_signed),
                lo,
                hi,
                int(inv) if inv is not None else 0,
                int(inv is not None),
                kind,
            )
            sig_f[k] = (float(s.scale), float(s.offset))
            sig_names.append((m.name, s.name))
            units.append(s.unit or "")
            comments.append(s.comment or "")
            k += 1
        msg_i[mi, M_E2E] = int(has_crc and has_ctr)
        id_to_msg[m.frame_id] = mi
        names.append(m.name)
    return Layout(
        msg_i,
        sig_i,
        sig_f,
        id_to_msg,
        tuple(names),
        tuple(sig_names),
        tuple(units),
        tuple(comments),
    )
