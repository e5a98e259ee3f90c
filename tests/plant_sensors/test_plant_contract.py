"""The plant's frames are what cantools and the SPEC's CRC give, and the ECU decodes them OK.

The plant encodes the contract itself (plant.contract: quantization, bit placement learnt
from cantools, its own CRC-8), independently of the ECU's codec. This test is the third
reading of the contract: for every frame the broadcaster sends it builds the expected frame
from the physical values the plant meant to send, with
  * the SPEC's quantization written here (round half up, saturation at the DBC range, NaN
    -> the InvalidRaw attribute),
  * cantools' own ``Message.encode(raw, scaling=False)`` for the bits,
  * the E2E header from the SPEC: counter j mod 15, byte 0 the CRC-8 (0x1D, init 0, no XOR
    out) over [Data ID low, Data ID high] + bytes 1.., computed here as a remainder of
    polynomial division over GF(2) (not the shift register of either implementation),
and then feeds the plant's frames to the ECU's codec, which must take every one of them
(verdict OK) with the values the plant meant. Inputs: 1 s of the two-track paper scenario
with realistic sensors, then 100 cycles of random values with NaN, inf, out-of-range and
exact half-LSB values (the edges of the quantization). Every truth Data ID is above 0xFF.
"""

from __future__ import annotations

import math

import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.ecu.com import e2e as ecu_e2e
from vecu.ecu.com.codec import Codec
from vecu.plant import truth as T
from vecu.plant.broadcaster import INPUT_SIGNALS, TRUTH_SIGNALS, TRUTH_YAW, Broadcaster, wrap_yaw
from vecu.plant.contract.encoder import Encoder
from vecu.plant.sensors import SensorSuite
from vecu.plant.sensors import slots as S
from vecu.tools.cli.plantopts import load_scenario, make_simulation, sensor_config

PERIOD_NS = 10_000_000
# plant frames per cycle: one per message of the input and the truth DBC
N_PLANT = sum(
    len(cantools.database.load_file(str(dbc.path(n))).messages) for n in (dbc.INPUTS, dbc.TRUTH)
)


def gf2_crc(data: bytes, init: int = 0x00, xorout: int = 0x00) -> int:
    """CRC-8 with polynomial x^8+x^4+x^3+x^2+1 as (message * x^8) mod P over GF(2);
    a non-zero init is the same as XOR-ing it into the first byte."""
    d = bytearray(data)
    d[0] ^= init
    rem = int.from_bytes(d, "big") << 8
    while rem.bit_length() > 8:
        rem ^= 0x11D << (rem.bit_length() - 9)
    return rem ^ xorout


def test_reference_crc_is_the_spec_crc():
    assert gf2_crc(b"123456789", 0xFF, 0xFF) == 0x4B
    assert gf2_crc(bytes([0x23, 0x01]) + bytes(7)) == 0xCC
    assert gf2_crc(bytes([0x23, 0x01, 0x01]) + bytes(6)) == 0x91


class _Bus:
    def __init__(self) -> None:
        self.frames: list[tuple[int, bytes]] = []

    def send(self, msg, timeout=None) -> None:
        self.frames.append((msg.arbitration_id, bytes(msg.data)))


class _Replay:
    """A sensor suite that returns recorded measurement vectors, one per sample."""

    def __init__(self, meas: list[np.ndarray]) -> None:
        self.meas, self.i = meas, 0

    def sample(self, t_ns: int) -> np.ndarray:
        self.i += 1
        return self.meas[self.i - 1]


def _inputs() -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(measurement vectors, truth vectors), one per 10 ms cycle."""
    sim = make_simulation(load_scenario("paper_braking_in_turn"), "twotrack", 0)
    suite = SensorSuite(sensor_config("realistic"), seed=0)
    suite.attach(sim)
    meas, truth = [], []
    for k in range(100):
        sim.advance_to(k * PERIOD_NS)
        meas.append(suite.sample(k * PERIOD_NS).copy())
        truth.append(sim.truth.copy())
    rng = np.random.default_rng(7)
    for _ in range(100):
        m = rng.normal(0, 1, S.N_MEAS) * rng.choice([0.01, 1, 100, 1e4, 1e6], S.N_MEAS)
        tr = rng.normal(0, 1, T.N_TRUTH) * rng.choice([0.01, 1, 100, 1e4, 1e6], T.N_TRUTH)
        m[S.WS] = (rng.integers(0, 60000) + 0.5) * 0.01  # exact half LSBs
        m[S.AX] = (rng.integers(-30000, 30000) + 0.5) * 0.01
        m[S.SWA] = (rng.integers(-30000, 30000) + 0.5) * 0.001
        tr[T.FX] = (rng.integers(-2000, 2000) + 0.5) * 5.0
        m[S.WS_QUALITY : S.WS_QUALITY + 4] = rng.integers(0, 6, 4)
        m[S.IMU_QUALITY], m[S.SAS_QUALITY] = rng.integers(0, 4, 2)
        for arr in (m, tr):
            arr[rng.random(arr.size) < 0.1] = np.nan
            inf = rng.random(arr.size) < 0.02
            arr[inf] = rng.choice([np.inf, -np.inf], int(inf.sum()))
        meas.append(m)
        truth.append(tr)
    return meas, truth


def _physical(meas: np.ndarray, truth: np.ndarray) -> dict[tuple[str, str], float]:
    """What the plant means to send: (message, signal) -> physical value."""
    want = {(m, s): float(meas[slot]) for m, s, slot in INPUT_SIGNALS}
    want.update({(m, s): float(truth[slot]) for m, s, slot in TRUTH_SIGNALS})
    angle, turns = wrap_yaw(float(truth[T.YAW]))
    want[(TRUTH_YAW[0], TRUTH_YAW[1])] = angle
    want[(TRUTH_YAW[0], TRUTH_YAW[2])] = turns
    return want


def _raw(sig: cantools.database.can.Signal, v: float) -> tuple[int, bool]:
    """The SPEC's quantization of one physical value: (raw, saturated)."""
    n = sig.length
    lo, hi = (-(2 ** (n - 1)), 2 ** (n - 1) - 1) if sig.is_signed else (0, 2**n - 1)
    a, b = sorted(((sig.minimum - sig.offset) / sig.scale, (sig.maximum - sig.offset) / sig.scale))
    lo, hi = max(lo, math.ceil(a - 1e-6)), min(hi, math.floor(b + 1e-6))
    attrs = sig.dbc.attributes
    if math.isnan(v):
        return (attrs["InvalidRaw"].value, False) if "InvalidRaw" in attrs else (lo, True)
    x = (v - sig.offset) / sig.scale
    if x <= lo or x >= hi:
        return (lo if x <= lo else hi), not lo - 0.5 <= x < hi + 0.5
    return min(max(math.floor(x + 0.5), lo), hi), False


@pytest.fixture(scope="module")
def sent():
    meas, truth = _inputs()
    bus = _Bus()
    bc = Broadcaster(bus, _Replay(meas), dbc.path(dbc.INPUTS), dbc.path(dbc.TRUTH))
    for k, tr in enumerate(truth):
        bc.send_due(k * PERIOD_NS, tr)
    assert len(bus.frames) == N_PLANT * len(truth)
    saturations = int(bc.inputs.saturations.sum() + bc.truth.saturations.sum())
    return meas, truth, bus.frames, saturations


def test_plant_frames_are_what_cantools_and_the_spec_crc_give(sent):
    meas, truth, frames, saturations = sent
    db = cantools.database.Database()
    for name in (dbc.INPUTS, dbc.TRUTH):
        db.add_dbc_file(str(dbc.path(name)))
    counters: dict[int, int] = {}
    n_sat = 0
    for j, (fid, data) in enumerate(frames):
        m = db.get_message_by_frame_id(fid)
        want = _physical(meas[j // N_PLANT], truth[j // N_PLANT])
        quant = {s.name: _raw(s, want[(m.name, s.name)]) for s in m.signals
                 if s.name not in ("CRC", "COUNTER")}  # fmt: skip
        raw = {name: r for name, (r, _) in quant.items()}
        n_sat += sum(sat for _, sat in quant.values())
        raw["COUNTER"] = counters.get(fid, 0)
        counters[fid] = (raw["COUNTER"] + 1) % 15
        expect = bytearray(m.encode({**raw, "CRC": 0}, scaling=False, strict=False))
        data_id = m.dbc.attributes["E2E_DataID"].value
        expect[0] = gf2_crc(bytes([data_id & 0xFF, data_id >> 8]) + bytes(expect[1:]))
        assert data == bytes(expect), (j, m.name, data.hex(), expect.hex())
    assert len(counters) == N_PLANT
    assert saturations == n_sat > 1000  # every saturation counted, none else


def test_the_ecu_takes_every_plant_frame(sent):
    meas, truth, frames, _ = sent
    codecs = [Codec.from_dbc(dbc.path(dbc.INPUTS)), Codec.from_dbc(dbc.path(dbc.TRUTH))]
    taken = 0
    for j, (fid, data) in enumerate(frames):
        codec = next(c for c in codecs if c.index_of_id(fid) >= 0)
        mi = codec.index_of_id(fid)
        assert codec.decode(mi, data) == ecu_e2e.OK, (j, codec.message_names[mi])
        want = _physical(meas[j // N_PLANT], truth[j // N_PLANT])
        name = codec.message_names[mi]
        for k in codec.message_slots(mi):
            sig = codec.layout.signal_names[k][1]
            if sig in ("CRC", "COUNTER"):
                continue
            got, v = codec.values[k], want[(name, sig)]
            lsb, offset = codec.layout.sig_f[k]
            lo, hi = codec.layout.sig_i[k, 3:5] * lsb + offset  # the DBC range, as raws
            if math.isnan(v):  # unknown: the invalid value (a quality: its lowest code)
                assert math.isnan(got) if not sig.endswith("QUALITY") else got == lo, (j, sig)
            else:  # saturated values sit at the range ends
                assert abs(got - min(max(v, lo), hi)) <= lsb / 2 + 1e-9, (j, name, sig, v, got)
        taken += 1
    assert taken == len(frames) == N_PLANT * 200


def test_bit_placement_is_cantools_for_any_layout(tmp_path):
    """Big-endian, odd starts, signed and unsigned, no E2E header: the encoder's frames are
    cantools' own encode of the same raws (the placement is learnt from cantools)."""
    from vecu.plant.contract.encoder import Encoder

    p = tmp_path / "mixed.dbc"
    p.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: A\nBO_ 291 MIXED: 8 A\n'
        ' SG_ BE_S : 7|13@0- (0.5,-3) [-2000|2000] "" A\n'
        ' SG_ BE_U : 18|9@0+ (1,0) [0|511] "" A\n'
        ' SG_ LE_S : 32|11@1- (0.25,0) [-256|255.75] "" A\n'
        ' SG_ LE_U : 43|14@1+ (2,1) [1|32767] "" A\n'
    )
    enc = Encoder.from_dbc(p)
    m = cantools.database.load_file(str(p)).get_message_by_name("MIXED")
    rng = np.random.default_rng(1)
    for _ in range(500):
        raw = {s.name: int(rng.integers(*_raw_limits(s))) for s in m.signals}
        for s in m.signals:
            enc.values[enc.signal_slot("MIXED", s.name)] = raw[s.name] * s.scale + s.offset
        assert bytes(enc.encode(0)) == m.encode(raw, scaling=False), raw
    assert enc.headers == [None]


def _raw_limits(sig) -> tuple[int, int]:
    """[lo, hi + 1) of the raws inside the signal's DBC range."""
    a, b = sorted(((sig.minimum - sig.offset) / sig.scale, (sig.maximum - sig.offset) / sig.scale))
    return math.ceil(a - 1e-9), math.floor(b + 1e-9) + 1


def test_the_encoders_unknown_names_are_one_sentence_naming_what_there_is():
    enc = Encoder.from_dbc(dbc.path(dbc.INPUTS))
    with pytest.raises(ConfigError, match="'NOPE' is not in the DBC; it has: WHEEL_SPEED_FRONT, "):
        enc.message_index("NOPE")
    with pytest.raises(ConfigError, match="'NOPE' is not in the DBC"):
        enc.signal_slot("NOPE", "WS_FL")
    with pytest.raises(
        ConfigError,
        match=r"'WS_RR' is not a data signal of message WHEEL_SPEED_FRONT; it has: .*WS_FL",
    ):
        enc.signal_slot("WHEEL_SPEED_FRONT", "WS_RR")
    assert enc.signal_slot("WHEEL_SPEED_FRONT", "WS_FR") == enc.signal_names.index(
        ("WHEEL_SPEED_FRONT", "WS_FR")
    )
