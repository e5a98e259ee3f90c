"""tools.cli.busopts: where the bus settings come from, and one sentence for every failure."""

from __future__ import annotations

import argparse
import errno
import socket

import can
import pytest

from vecu.tools.cli import busopts
from vecu.tools.cli.busopts import add_bus_arguments, open_bus, resolve_bus_config
from vecu.tools.cli.errors import UserError


@pytest.fixture(autouse=True)
def no_python_can_config(monkeypatch, tmp_path):
    """Isolate from the machine: no CAN_* variables, no ~/.canrc, empty can.rc."""
    for var in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setattr(can.util, "CONFIG_FILES", ["~/can.conf", "~/.canrc"])
    monkeypatch.setattr(can, "rc", {})


def _args(*argv: str, **defaults) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_bus_arguments(p, **defaults)
    return p.parse_args(list(argv))


def _fail(args: argparse.Namespace) -> str:
    with pytest.raises(UserError) as info:
        bus = open_bus(args)
        bus.shutdown()
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400
    return msg


def test_default_is_the_commands_virtual_bus():
    cfg = resolve_bus_config(_args())
    assert (cfg["interface"], cfg["channel"]) == ("virtual", "vecu")
    cfg = resolve_bus_config(_args(default_channel="other"))
    assert cfg["channel"] == "other"
    bus = open_bus(_args("--channel", "busopts-test"))
    try:
        assert isinstance(bus, can.BusABC)
    finally:
        bus.shutdown()


def test_python_can_environment_is_used_without_interface(monkeypatch):
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", "from-env")
    monkeypatch.setenv("CAN_BITRATE", "250000")
    cfg = resolve_bus_config(_args())
    assert (cfg["interface"], cfg["channel"], cfg["bitrate"]) == ("virtual", "from-env", 250000)
    # the command line wins over the environment
    cfg = resolve_bus_config(_args("--channel", "cli", "--bitrate", "500000"))
    assert (cfg["channel"], cfg["bitrate"]) == ("cli", 500000)


def test_python_can_config_files(tmp_path):
    ini = tmp_path / "bus.ini"
    ini.write_text(
        "[default]\ninterface = virtual\nchannel = from-file\n"
        "[rig]\ninterface = virtual\nchannel = rig-channel\nreceive_own_messages = True\n"
    )
    assert resolve_bus_config(_args("--bus-config", str(ini)))["channel"] == "from-file"
    cfg = resolve_bus_config(_args("--bus-config", f"{ini}:rig"))
    assert cfg["channel"] == "rig-channel" and cfg["receive_own_messages"] is True
    (tmp_path / ".canrc").write_text("[default]\ninterface = virtual\nchannel = canrc\n")
    assert resolve_bus_config(_args())["channel"] == "canrc"  # python-can's own file
    assert "does not exist" in _fail(_args("--bus-config", str(tmp_path / "none.ini")))


def test_bus_opt_values_are_typed():
    cfg = resolve_bus_config(
        _args("--bus-opt", "receive_own_messages=True", "--bus-opt", "rx_queue_size=5")
    )
    assert cfg["receive_own_messages"] is True and cfg["rx_queue_size"] == 5
    assert "KEY=VALUE" in _fail(_args("--bus-opt", "oops"))


def test_unknown_interface():
    msg = _fail(_args("--interface", "nosuchbus"))
    assert "unknown CAN interface 'nosuchbus'" in msg and "socketcan" in msg


def test_socketcan_missing_channel_and_missing_device(monkeypatch):
    assert "--channel vcan0" in _fail(_args("--interface", "socketcan"))
    monkeypatch.setattr(busopts, "_netdev_missing", lambda name: True)
    msg = _fail(_args("--interface", "socketcan", "--channel", "vcan7"))
    assert msg == (
        "CAN device 'vcan7' does not exist; create it with: "
        "sudo ip link add dev vcan7 type vcan && sudo ip link set up vcan7"
    )
    assert "plug in the adapter" in _fail(_args("--interface", "socketcan", "--channel", "can0"))


def _raising(exc: BaseException):
    def bus(**kwargs):
        raise exc

    return bus


@pytest.mark.parametrize(
    ("iface", "channel", "exc", "needle"),
    [
        ("socketcan", "vcan0", OSError(errno.ENODEV, "No such device"), "sudo ip link add"),
        ("socketcan", "vcan0", OSError(errno.EAFNOSUPPORT, "nope"), "modprobe"),
        ("socketcan", "vcan0", OSError(errno.ENETDOWN, "down"), "sudo ip link set up vcan0"),
        ("socketcan", "can0", PermissionError(errno.EPERM, "denied"), "permission denied"),
        ("udp_multicast", "239.74.163.2", OSError(errno.ENODEV, "No such device"), "ip route"),
        ("udp_multicast", "239.74.163.2", OSError(errno.ENETUNREACH, "unreachable"), "route"),
        ("udp_multicast", "nohost", socket.gaierror(-2, "Name unknown"), "multicast group"),
        (
            "udp_multicast",
            "239.74.163.2",
            can.CanInterfaceNotImplementedError("msgpack not installed"),
            "pip install msgpack",
        ),
        ("pcan", "PCAN_USBBUS1", OSError("pcanbasic library not found."), "vendor driver"),
        ("kvaser", "0", NameError("name 'canGetNumberOfChannels' is not defined"), "driver"),
        ("virtual", "x", can.CanInitializationError("boom\nsecond line"), "boom"),
    ],
)
def test_every_failure_is_one_sentence_with_a_fix(monkeypatch, iface, channel, exc, needle):
    monkeypatch.setattr(busopts, "_netdev_missing", lambda name: False)  # skip the /sys check
    monkeypatch.setattr(can, "Bus", _raising(exc))
    msg = _fail(_args("--interface", iface, "--channel", channel))
    assert needle in msg
