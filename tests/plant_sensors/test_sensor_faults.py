"""Sensor faults (``plant.sensors.faults``): each kind against the fault-free suite, same seed.

A suite with faults and one without are fed the same synthetic truth (realistic sensors,
seed 3, 1 ms plant steps, 100 Hz samples). Pass criteria: before onset and from ``end`` on the
samples are bit-identical to the fault-free ones; inside the window each kind is exactly its
documented transformation of the fault-free sample (restated here, not imported); faults
compose in the order given; a file's mistakes are one-sentence ``ConfigError``s naming the
key; ``vecu run`` with a 10 % wheel scale flags that wheel, and a bad fault file exits 2.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vecu.common.errors import ConfigError
from vecu.plant import truth as T
from vecu.plant.sensors import SensorConfig, SensorFault, SensorSuite, catalogue, load_toml
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.faults import FaultInjector

FL, FR, RL, RR = range(4)
T_END = 3.0  # [s] of synthetic truth
ON, OFF = 1.0, 2.0  # [s] window of the faults below
ROOT = Path(__file__).parents[2]
EXAMPLE = ROOT / "tools" / "campaign" / "examples" / "sensor_fault.toml"


def varying(t: float, tr: np.ndarray) -> None:
    """Every sensed value moves; the wheels differ; RL stands still (quality not available)."""
    vx = 20.0 + t
    tr[T.VX] = vx
    tr[T.YAW_RATE] = 0.2 * math.sin(t)
    tr[T.AX] = 1.0 + 0.5 * math.sin(3.0 * t)
    tr[T.AY] = 2.0 * math.cos(t)
    tr[T.SWA] = 0.3 * math.sin(2.0 * t)
    for k in range(4):
        tr[T.OMEGA + k] = vx / 0.3 * (1.0 + 0.01 * k)
    tr[T.OMEGA + RL] = 0.0


@pytest.fixture(scope="module")
def base():
    """(sample times [s], fault-free samples) of the realistic suite, seed 3."""
    return _samples(())


def _samples(faults: tuple[SensorFault, ...]) -> tuple[np.ndarray, np.ndarray]:
    suite = SensorSuite(dataclasses.replace(SensorConfig.realistic(), faults=faults), seed=3)
    tr, out = T.new_truth(), []
    for k in range(round(T_END * 1000) + 1):  # 1 ms plant steps
        t_ns = k * 1_000_000
        varying(t_ns * 1e-9, tr)
        suite.on_plant_step(tr, t_ns)
        if t_ns % 10_000_000 == 0:
            out.append(suite.sample(t_ns).copy())
    m = np.array(out)
    return np.arange(m.shape[0]) * 0.01, m


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


def _scaled(slots, factor):
    def fn(b, t, i):
        e = b.copy()
        e[:, slots] *= factor
        return e

    return fn


def _added(slot, add):
    def fn(b, t, i):
        e = b.copy()
        e[:, slot] += add
        return e

    return fn


def _held(slots):
    def fn(b, t, i):
        e = b.copy()
        e[:, slots] = b[i[0], slots]  # the first sample at or after onset
        return e

    return fn


def _drift(b, t, i):
    e = b.copy()
    e[:, S.WS + RR] *= 1.0 + 0.05 * (t - ON)
    return e


def _swap(b, t, i):
    e = b.copy()
    for off in (S.WS, S.WS_QUALITY):
        e[:, [off + FL, off + RL]] = b[:, [off + RL, off + FL]]
    return e


def _rotated(b, t, i):
    a = math.radians(30.0)
    e = b.copy()
    e[:, S.AX] = b[:, S.AX] * math.cos(a) + b[:, S.AY] * math.sin(a)
    e[:, S.AY] = -b[:, S.AX] * math.sin(a) + b[:, S.AY] * math.cos(a)
    return e


WS_FR_RR = [S.WS + FR, S.WS + RR]
CASES = {  # fault (window [ON, OFF)) -> expected samples in the window from the fault-free ones
    "wheel_scale": (SensorFault("wheel_scale", ("FR", "RR"), 0.03), _scaled(WS_FR_RR, 1.03)),
    "wheel_drift": (SensorFault("wheel_drift", ("RR",), 0.05), _drift),
    "wheel_swap": (SensorFault("wheel_swap", ("FL", "RL")), _swap),
    "wheel_stuck": (SensorFault("wheel_stuck", ("FL", "FR")), _held([S.WS + FL, S.WS + FR])),
    "steer_offset": (SensorFault("steer_offset", size=5.0), _added(S.SWA, math.radians(5.0))),
    "steer_scale": (SensorFault("steer_scale", size=-0.2), _scaled([S.SWA], 0.8)),
    "steer_sign": (SensorFault("steer_sign"), _scaled([S.SWA], -1.0)),
    "gyro_stuck": (SensorFault("gyro_stuck"), _held([S.YAW_RATE])),
    "gyro_offset": (SensorFault("gyro_offset", size=0.05), _added(S.YAW_RATE, 0.05)),
    "gyro_scale": (SensorFault("gyro_scale", size=0.1), _scaled([S.YAW_RATE], 1.1)),
    "ax_sign": (SensorFault("ax_sign"), _scaled([S.AX], -1.0)),
    "ay_sign": (SensorFault("ay_sign"), _scaled([S.AY], -1.0)),
    "ax_offset": (SensorFault("ax_offset", size=-1.5), _added(S.AX, -1.5)),
    "ay_offset": (SensorFault("ay_offset", size=2.0), _added(S.AY, 2.0)),
    "imu_yaw": (SensorFault("imu_yaw", size=30.0), _rotated),
}


@pytest.mark.parametrize("kind", list(CASES))
def test_kind_is_its_transformation_inside_the_window_only(base, kind):
    fault, expect = CASES[kind]
    t, b = base
    _, m = _samples((dataclasses.replace(fault, onset=ON, end=OFF),))
    before, inside, after = t < ON - 1e-9, (t > ON - 1e-9) & (t < OFF - 1e-9), t > OFF - 1e-9
    assert _same(m[before], b[before]) and _same(m[after], b[after])
    i = np.flatnonzero(inside)
    e = expect(b[inside], t[inside], i - i[0])
    assert not _same(m[inside], b[inside]), "the fault changes something"
    np.testing.assert_allclose(m[inside], e, rtol=1e-12, atol=1e-12)


def test_stuck_and_spike_start_at_the_first_sample_at_or_after_onset(base):
    _, b = base
    onset = 1.005  # between two samples: the first affected is the one at 1.01 s
    stuck = SensorFault("gyro_stuck", onset=onset), SensorFault("wheel_stuck", ("FR",), onset=0.5)
    _, m = _samples(stuck)
    k, j = round(1.01 / 0.01), round(0.5 / 0.01)
    assert _same(m[:j], b[:j]) and _same(m[:k, S.AX :], b[:k, S.AX :])
    assert (m[k:, S.YAW_RATE] == b[k, S.YAW_RATE]).all() and b[k, S.YAW_RATE] != b[-1, S.YAW_RATE]
    assert (m[j:, S.WS + FR] == b[j, S.WS + FR]).all() and len(set(b[j:, S.WS + FR])) > 100
    assert (m[:, S.WS_QUALITY + FR] == b[:, S.WS_QUALITY + FR]).all()  # quality unchanged

    _, m = _samples((SensorFault("gyro_spike", size=1.0, onset=onset, cycles=3),))
    d = m[:, S.YAW_RATE] - b[:, S.YAW_RATE]
    assert np.flatnonzero(d).tolist() == [k, k + 1, k + 2]
    np.testing.assert_allclose(d[k : k + 3], 1.0, rtol=1e-12)
    _, m = _samples((SensorFault("gyro_spike", size=-2.0, onset=onset),))  # default: 1 sample
    assert np.flatnonzero(m[:, S.YAW_RATE] != b[:, S.YAW_RATE]).tolist() == [k]


@pytest.mark.parametrize(
    ("sender", "lo", "hi"),
    [("abs", S.WS, S.WS_QUALITY + 4), ("imu", S.AX, S.IMU_QUALITY + 1), ("sas", S.SWA, S.N_MEAS)],
)
def test_delay_reports_a_senders_slots_cycles_samples_late(base, sender, lo, hi):
    _, b = base
    lag, k0, k1 = 3, round(ON / 0.01), round(OFF / 0.01)
    _, m = _samples((SensorFault("delay", onset=ON, end=OFF, cycles=lag, sender=sender),))
    own = np.zeros(S.N_MEAS, dtype=bool)
    own[lo:hi] = True
    assert _same(m[:, ~own], b[:, ~own])  # the other senders untouched
    assert _same(m[:k0], b[:k0]) and _same(m[k1:], b[k1:])
    assert _same(m[k0:k1, lo:hi], b[k0 - lag : k1 - lag, lo:hi])  # values and qualities
    # from the run's start: the oldest kept sample until `lag` samples exist
    _, m = _samples((SensorFault("delay", cycles=lag, sender=sender),))
    assert _same(m[: lag + 1, lo:hi], np.repeat(b[:1, lo:hi], lag + 1, axis=0))
    assert _same(m[lag:, lo:hi], b[:-lag, lo:hi])


def test_faults_compose_in_the_order_given(base):
    _, b = base
    ofs, sc = SensorFault("steer_offset", size=10.0), SensorFault("steer_scale", size=0.5)
    _, m1 = _samples((ofs, sc))
    _, m2 = _samples((sc, ofs))
    a = math.radians(10.0)
    np.testing.assert_allclose(m1[:, S.SWA], (b[:, S.SWA] + a) * 1.5, rtol=1e-12)
    np.testing.assert_allclose(m2[:, S.SWA], b[:, S.SWA] * 1.5 + a, rtol=1e-12)
    # a delay after a scale delays the scaled value
    scale, delay = SensorFault("gyro_scale", size=0.5), SensorFault("delay", cycles=2, sender="imu")
    _, m = _samples((scale, delay))
    np.testing.assert_allclose(m[2:, S.YAW_RATE], 1.5 * b[:-2, S.YAW_RATE], rtol=1e-12)


def test_fault_free_path_is_bit_identical(base):
    """No faults: no injector at all; faults not yet due: the very same samples (no random
    draw, no state of the sensor models touched)."""
    assert SensorSuite(SensorConfig.realistic()).faults is None
    _, b = base
    _, plain = _samples(())
    assert _same(plain, b)
    late = tuple(dataclasses.replace(f, onset=T_END + 1.0) for f, _ in CASES.values())
    late += (SensorFault("delay", onset=T_END + 1.0, cycles=5, sender="abs"),)
    _, m = _samples(late)
    assert _same(m, b)


def test_injector_alone_alters_in_place():
    inj = FaultInjector((SensorFault("ax_offset", size=1.0, onset=0.5),))
    m = S.new_measurement()
    m[S.AX] = 2.0
    inj.apply(499_999_999, m)
    assert m[S.AX] == 2.0
    inj.apply(500_000_000, m)
    assert m[S.AX] == 3.0


def test_catalogue_names_valid_single_faults_at_2s():
    cat = catalogue()
    for name in ("wheel_scale_RR_0.5pct", "wheel_scale_RR_10pct", "wheel_scale_rear_3pct",
                 "wheel_scale_all_3pct", "wheel_drift_RR", "wheel_swap_FL_RL", "wheel_stuck_FL",
                 "steer_offset_0.5deg", "steer_offset_5deg", "steer_sign", "gyro_spike_1rad",
                 "gyro_offset_5deg", "imu_yaw_5deg", "delay_imu_1", "delay_sas_1",
                 "delay_abs_1"):  # fmt: skip
        assert name in cat
    assert cat["wheel_scale_RR_1.5pct"] == (SensorFault("wheel_scale", ("RR",), 0.015, 2.0),)
    assert cat["wheel_scale_rear_3pct"][0].wheels == ("RL", "RR")
    assert cat["gyro_offset_5deg"][0].size == pytest.approx(math.radians(5.0))
    for faults in cat.values():
        assert len(faults) == 1 and faults[0].onset == 2.0
        FaultInjector(faults)  # each one valid


# -- the TOML file ---------------------------------------------------------------------------


def _toml(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "faults.toml"
    p.write_text(text)
    return p


def test_toml_round_trip(tmp_path):
    p = _toml(tmp_path, """base = "ideal"
[imu]
enabled = true
[[fault]]
kind = "wheel_scale"
wheels = ["rear", "FL"]
size = 0.015
onset = 2
end = 5.0
[[fault]]
kind = "delay"
sender = "sas"
cycles = 4
[[fault]]
kind = "gyro_spike"
size = -1
onset = 1.5
[[fault]]
kind = "wheel_swap"
wheels = "left"
""")  # fmt: skip
    cfg = load_toml(p)
    assert cfg.imu.enabled and not cfg.abs.enabled
    assert cfg.faults == (
        SensorFault("wheel_scale", ("RL", "RR", "FL"), 0.015, 2.0, 5.0),
        SensorFault("delay", cycles=4, sender="sas"),
        SensorFault("gyro_spike", size=-1.0, onset=1.5),
        SensorFault("wheel_swap", ("FL", "RL")),
    )
    assert type(cfg.faults[0].onset) is float and type(cfg.faults[2].size) is float
    assert load_toml(_toml(tmp_path, 'base = "ideal"\n')).faults == ()


def test_shipped_example_loads_and_is_a_catalogue_case():
    cfg = load_toml(EXAMPLE)
    assert cfg.faults == catalogue()["wheel_scale_RR_1.5pct"]


def test_campaign_example_sweeps_the_example_fault_file():
    from vecu.tools.campaign.spec import load_spec

    spec = load_spec(EXAMPLE.with_name("fault_catalogue.toml"))
    files = {c.sensors for c in spec.cells} - {"realistic"}
    assert files == {str(EXAMPLE.resolve())} and len(spec.cells) == 12


W = '[[fault]]\nkind = "wheel_scale"\nwheels = ["RR"]\n'
BAD = [  # (file text, what the message must name)
    ("[fault]\nkind = 'ax_sign'\n", "[[fault]]"),
    ("[[fault]]\nsize = 1.0\n", "missing key 'kind'"),
    ("[[fault]]\nkind = 'wheel_wobble'\n", "unknown kind 'wheel_wobble'"),
    ("[[fault]]\nkind = 4\n", "unknown kind 4"),
    ('[[fault]]\nkind = "wheel_scale"\nsize = 0.01\n', "missing key 'wheels'"),
    ('[[fault]]\nkind = "wheel_scale"\nwheels = ["RR"]\n', "missing key 'size'"),
    (W + "size = 0.01\nsizes = 2\n", "unknown key 'sizes'"),
    (W + "size = 0.01\nsender = 'abs'\n", "does not use 'sender'"),
    ("[[fault]]\nkind = 'steer_sign'\nsize = 0.0\n", "does not use 'size'"),
    ("[[fault]]\nkind = 'ax_sign'\ncycles = 2\n", "does not use 'cycles'"),
    ("[[fault]]\nkind = 'gyro_stuck'\nwheels = ['FL']\n", "does not use 'wheels'"),
    (W + "size = 'big'\n", "size must be a finite number"),
    (W + "size = true\n", "size must be a finite number"),
    (W + "size = nan\n", "size must be a finite number"),
    (W + "size = 0.01\nonset = inf\n", "onset must be a finite number"),
    (W + "size = 0.6\n", "size must be in [-0.5, 0.5]"),
    ('[[fault]]\nkind = "wheel_drift"\nwheels = ["RR"]\nsize = -0.2\n', "size must be in [-0.1"),
    ("[[fault]]\nkind = 'steer_offset'\nsize = 46\n", "size must be in [-45, 45] (deg"),
    ("[[fault]]\nkind = 'imu_yaw'\nsize = 181\n", "size must be in [-180, 180]"),
    ("[[fault]]\nkind = 'ay_offset'\nsize = -21\n", "size must be in [-20, 20]"),
    ('[[fault]]\nkind = "wheel_scale"\nwheels = ["RX"]\nsize = 0.01\n', "unknown wheel 'RX'"),
    ('[[fault]]\nkind = "wheel_scale"\nwheels = [1]\nsize = 0.01\n', "wheels must be a list"),
    ('[[fault]]\nkind = "wheel_stuck"\nwheels = ["rear", "RR"]\n', "wheels names a wheel twice"),
    ('[[fault]]\nkind = "wheel_stuck"\nwheels = []\n', "wheels must name at least one"),
    ('[[fault]]\nkind = "wheel_swap"\nwheels = ["FL"]\n', "wheels must name exactly 2"),
    ('[[fault]]\nkind = "wheel_swap"\nwheels = "all"\n', "wheels must name exactly 2"),
    (W + "size = 0.01\nonset = 2.0\nend = 2.0\n", "end must be a finite time after onset"),
    (W + "size = 0.01\nonset = -1.0\n", "onset must be a finite time >= 0"),
    ("[[fault]]\nkind = 'delay'\ncycles = 1\n", "missing key 'sender'"),
    ("[[fault]]\nkind = 'delay'\nsender = 'imu'\n", "missing key 'cycles'"),
    ("[[fault]]\nkind = 'delay'\nsender = 'gps'\ncycles = 1\n", "sender must be one of abs"),
    ("[[fault]]\nkind = 'delay'\nsender = 'imu'\ncycles = 51\n", "cycles must be 1 .. 50"),
    ("[[fault]]\nkind = 'delay'\nsender = 'imu'\ncycles = 0\n", "cycles must be 1 .. 50"),
    ("[[fault]]\nkind = 'delay'\nsender = 'imu'\ncycles = 1.0\n", "cycles must be an integer"),
    ("[[fault]]\nkind = 'gyro_spike'\nsize = 9.0\n", "size must be in [-5, 5] (rad/s"),
    ("[faults]\n", "unknown section 'faults'"),
]


@pytest.mark.parametrize(("text", "needle"), BAD, ids=[n for _, n in BAD])
def test_bad_fault_table_is_one_sentence_naming_the_key(tmp_path, text, needle):
    with pytest.raises(ConfigError) as info:
        load_toml(_toml(tmp_path, text))
    msg = str(info.value)
    assert needle in msg, msg
    assert "\n" not in msg and msg.endswith(".") and str(tmp_path) in msg


@pytest.mark.parametrize(
    ("fault", "needle"),
    [
        (SensorFault("steer_sign", size=1.0), "takes no size"),
        (SensorFault("wheel_scale", ["RR"], 0.01), "wheels must be a tuple"),  # type: ignore[arg-type]
        (SensorFault("gyro_spike", size=1.0, cycles=True), "cycles must be an integer"),
        (SensorFault("ax_offset", size=1.0, end=math.nan), "end must be a finite time"),
        (SensorFault("ax_offset", size=math.inf), "size must be a finite number"),
    ],
)
def test_a_bad_fault_in_code_is_refused_by_the_suite(fault, needle):
    with pytest.raises(ConfigError, match=needle):
        SensorSuite(SensorConfig(faults=(fault,)))


# -- end to end: vecu run ----------------------------------------------------------------------


@pytest.mark.slow
def test_vecu_run_flags_a_mis_scaled_wheel(tmp_path):
    from vecu.tools.cli import main

    sensors = _toml(tmp_path, W + "size = 0.10\nonset = 1.0\n")
    out = tmp_path / "run"
    argv = ["run", "--scenario", "paper_braking_in_turn", "--sensors", str(sensors),
            "--duration", "3", "--out", str(out), "--no-progress", "--no-report"]  # fmt: skip
    assert main(argv) == 0
    c = json.loads((out / "summary.json").read_text())["counters"]
    assert c["inconsistent_cycles_RR"] > 0
    assert c["inconsistent_cycles_FL"] == c["inconsistent_cycles_FR"] == 0


def test_vecu_run_with_a_bad_fault_file_exits_2_with_one_line(tmp_path):
    sensors = _toml(tmp_path, W + "size = 0.9\n")
    argv = [sys.executable, "-m", "vecu.tools.cli", "run", "--sensors", str(sensors),
            "--duration", "3", "--out", str(tmp_path / "run"), "--no-progress"]  # fmt: skip
    res = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "size must be in [-0.5, 0.5]" in lines[0], res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "run").exists()


def test_the_sensor_file_of_vecu_plant_help_loads_with_its_fault(tmp_path):
    """The [[fault]] example `vecu plant --help` teaches is a file the plant takes as it is."""
    from vecu.tools.cli.commands.plant import DESCRIPTION
    from vecu.tools.cli.plantopts import sensor_config

    text = DESCRIPTION.split("a sensor file with a fault", 1)[1].split("\n\n", 1)[0]
    body = [ln[2:] for ln in text.splitlines()[2:] if ln.startswith("  ")]
    path = tmp_path / "from_help.toml"
    path.write_text("\n".join(body) + "\n")
    cfg = sensor_config(str(path))
    (fault,) = cfg.faults
    assert (fault.kind, fault.wheels, fault.size, fault.onset) == (
        "wheel_scale",
        ("RR",),
        0.015,
        2.0,
    )
