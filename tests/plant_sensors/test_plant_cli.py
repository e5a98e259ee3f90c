"""``vecu plant`` in-process on the virtual bus (lockstep), and its one-line errors."""

from __future__ import annotations

import uuid
from collections import Counter

import can
import cantools
import pytest

from vecu import dbc
from vecu.ecu.com import e2e
from vecu.ecu.com.codec import Codec
from vecu.plant import simulator  # noqa: F401  (the real plant: a broken import fails, never skips)
from vecu.plant import truth as T
from vecu.tools.cli import main
from vecu.tools.cli.commands import plant as plant_cmd

# plant frames per cycle: one per message of the input and the truth DBC
N_PLANT = sum(
    len(cantools.database.load_file(str(dbc.path(n))).messages) for n in (dbc.INPUTS, dbc.TRUTH)
)


class FakeSimulation:
    """A constant left turn with the Simulation interface (1 ms steps)."""

    def __init__(self, scenario, model="mb", seed=0):
        self.truth = T.new_truth()
        self.truth[T.VX] = 20.0
        self.truth[T.OMEGA : T.OMEGA + 4] = 20.0 / 0.3
        self.truth[T.YAW_RATE] = 0.2
        self.t_ns = 0
        self.dt_ns = 1_000_000
        self.duration_ns = round(scenario.duration * 1e9)
        self._listeners = []

    @property
    def finished(self):
        return self.t_ns >= self.duration_ns

    def add_step_listener(self, fn):
        self._listeners.append(fn)

    def advance_to(self, t_ns):
        while self.t_ns + self.dt_ns <= min(t_ns, self.duration_ns):
            self.t_ns += self.dt_ns
            self.truth[T.YAW] = 0.2 * self.t_ns * 1e-9
            for fn in self._listeners:
                fn(self.truth, self.t_ns)


@pytest.fixture
def listener():
    ch = f"plant-cli-{uuid.uuid4().hex}"
    bus = can.Bus(interface="virtual", channel=ch)
    try:
        yield bus, ch
    finally:
        bus.shutdown()


def _count(bus: can.BusABC) -> Counter:
    c: Counter = Counter()
    while (m := bus.recv(0)) is not None:
        c[m.arbitration_id] += 1
    return c


def _plant(args: str, ch: str | None = None) -> int:
    argv = ["plant", *args.split()]
    if ch is not None:
        argv += ["--interface", "virtual", "--channel", ch]
    return main(argv)


def test_lockstep_smoke_sends_the_scheduled_frames(monkeypatch, listener, capsys):
    monkeypatch.setattr(plant_cmd, "make_simulation", FakeSimulation)
    bus, ch = listener
    assert _plant("--lockstep --duration 0.5 --seed 4", ch) == 0
    counts = _count(bus)
    assert len(counts) == N_PLANT and set(counts.values()) == {50}  # 0.5 s at 10 ms
    assert f"{N_PLANT * 50} frames" in capsys.readouterr().out
    assert _plant("--lockstep --duration 0.2 --no-truth --sensors ideal", ch) == 0
    counts = _count(bus)
    assert set(counts) == {0xA0, 0xA1, 0xB0, 0xC0} and set(counts.values()) == {20}


def test_realtime_mode_sends_the_same_schedule(monkeypatch, listener):
    monkeypatch.setattr(plant_cmd, "make_simulation", FakeSimulation)
    bus, ch = listener
    assert _plant("--realtime --duration 0.1", ch) == 0
    counts = _count(bus)
    assert len(counts) == N_PLANT and set(counts.values()) == {10}


def test_smoke_with_the_real_plant(listener):
    """The multi-body plant through the ECU's own codec: every frame passes E2E, and the
    wheel speeds agree with the truth speed."""
    bus, ch = listener
    assert _plant("--lockstep --duration 0.3 --model mb --scenario step_steer", ch) == 0
    codec = Codec.from_dbc([dbc.path(dbc.INPUTS), dbc.path(dbc.TRUTH)])
    counts: Counter = Counter()
    while (m := bus.recv(0)) is not None:
        counts[m.arbitration_id] += 1
        mi = codec.index_of_id(m.arbitration_id)
        assert codec.decode(mi, m.data) == e2e.OK or counts[m.arbitration_id] == 1
    assert len(counts) == N_PLANT and set(counts.values()) == {30}
    ws = codec.values[codec.signal_slot("WHEEL_SPEED_FRONT", "WS_FL")]
    vx = codec.values[codec.signal_slot("TRUTH_VEHICLE_SPEED", "VX")]
    assert 0.25 < vx / ws < 0.5  # [m] a rolling radius


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ("--scenario no_such_scenario", "unknown scenario 'no_such_scenario'"),
        ("--sensors perfect", "--sensors must be one of"),
        ("--interface nosuchbus", "unknown CAN interface"),
        ("--interface socketcan --channel vcan-nope", "vcan-nope"),
        ("--duration -1", "--duration"),
    ],
)
def test_user_errors_exit_2_with_one_line(monkeypatch, capsys, args, needle):
    monkeypatch.setattr(plant_cmd, "make_simulation", FakeSimulation)
    assert _plant(f"--lockstep {args}") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vecu plant: error: ")
    assert needle in err


def test_bad_sensor_file_exits_2(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(plant_cmd, "make_simulation", FakeSimulation)
    p = tmp_path / "sensors.toml"
    p.write_text("[imu]\nsigma_az = 0.1\n")
    assert _plant(f"--lockstep --sensors {p}") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown setting 'sigma_az'" in err


def test_help_teaches_the_buses(capsys):
    with pytest.raises(SystemExit):
        main(["plant", "--help"])
    out = capsys.readouterr().out
    for needle in (
        "udp_multicast",
        "socketcan --channel vcan0",
        "ip link add dev vcan0",
        "--lockstep",
        "paper_braking_in_turn",
    ):
        assert needle in out
