"""Sensor fault files and commands (``plant.sensors.faults``): a ``--sensors`` file's faults
load and round-trip, the shipped example is a catalogue case, a file's or a caller's mistakes
are one-sentence ``ConfigError``s naming the key, and ``vecu run`` flags a mis-scaled wheel and
exits 2 on a bad fault file (the kinds' transformations: ``test_sensor_faults.py``).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from vecu.common.errors import ConfigError
from vecu.plant.sensors import SensorConfig, SensorFault, SensorSuite, catalogue, load_toml

ROOT = Path(__file__).parents[2]
EXAMPLE = ROOT / "tools" / "campaign" / "examples" / "sensor_fault.toml"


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
