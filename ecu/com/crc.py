"""CRC-8 SAE J1850 (polynomial 0x1D), table driven, as numba kernels.

Two parameterisations are used (SPEC section 2):

- the standard check algorithm, init 0xFF and final XOR 0xFF:
  ``crc8(b"123456789", 0xFF, 0xFF) == 0x4B``;
- the E2E Profile 1/11 *net* CRC, init 0x00 and no final XOR, computed over
  ``[DataID low, DataID high] + data[1:]`` (Data ID mode BOTH): for 8 zero bytes
  and Data ID 0x123 byte 0 is 0xCC with counter 0 and 0x91 with counter 1.
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel

POLY = 0x1D


def _make_table() -> np.ndarray:
    table = np.zeros(256, dtype=np.uint8)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[byte] = crc
    return table


CRC8_TABLE = _make_table()


@kernel
def crc8_update(crc: int, data: np.ndarray, start: int, stop: int, table: np.ndarray) -> int:
    """Feed ``data[start:stop]`` into a running CRC-8 (no init, no final XOR applied)."""
    for i in range(start, stop):
        crc = table[(crc ^ data[i]) & 0xFF]
    return crc


@kernel
def e2e_crc(data_id: int, data: np.ndarray, offset: int, length: int, table: np.ndarray) -> int:
    """Profile 11 style net CRC of the frame ``data[offset:offset+length]``.

    Computed over Data ID low, Data ID high, then the frame's bytes 1..length-1.
    """
    crc = table[(0x00 ^ (data_id & 0xFF)) & 0xFF]
    crc = table[(crc ^ ((data_id >> 8) & 0xFF)) & 0xFF]
    for i in range(offset + 1, offset + length):
        crc = table[(crc ^ data[i]) & 0xFF]
    return crc


def crc8(data: bytes, init: int = 0xFF, xorout: int = 0xFF) -> int:
    """CRC-8 SAE J1850 of ``data`` (slow path for tools and tests)."""
    arr = np.frombuffer(bytes(data), dtype=np.uint8)
    return int(crc8_update(init, arr, 0, arr.size, CRC8_TABLE)) ^ xorout
