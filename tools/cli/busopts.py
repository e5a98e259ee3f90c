"""Command-line options for the CAN bus, shared by every ``vecu`` command that opens one.

Where the bus settings come from, first match wins per key (python-can's own order, with the
command line in front and our default at the very end):

1. ``--interface``, ``--channel``, ``--bitrate`` and ``--bus-opt KEY=VALUE`` (repeatable;
   any keyword of the python-can bus class, e.g. ``--bus-opt receive_own_messages=True``;
   a flag python-can knows must be True or False, a bitrate an integer in range: ``bus_opt``);
2. python-can's ``can.rc``, then the environment variables ``CAN_INTERFACE``,
   ``CAN_CHANNEL``, ``CAN_BITRATE`` (and ``CAN_CONFIG``, a JSON dict);
3. a python-can config file: ``--bus-config FILE[:SECTION]`` (INI, section ``[default]``
   unless named), else python-can's usual files (``~/can.conf``, ``/etc/can.conf``,
   ``~/.can``, ``~/.canrc`` on Linux);
4. only if none of these names an interface: the command's default (``virtual`` on channel
   ``vecu``, which reaches other buses *in the same process* only).

``open_bus(args)`` opens it and turns every failure into ``tools.cli.errors.UserError`` with one
sentence that says what was wrong and how to fix it (a config file that is not INI, not text or
a folder included); ``describe_bus(bus, args)`` names what it really opened.
"""

from __future__ import annotations

import argparse
import configparser
import errno
import os
import socket
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vecu.common.errors import excerpt
from vecu.tools.cli.argtypes import int_range
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input

if TYPE_CHECKING:  # python-can is imported where a bus is configured or opened: --help is light
    import can

CHANNEL_EXAMPLES = {
    "virtual": "vecu",
    "udp_multicast": "239.74.163.2",
    "socketcan": "vcan0",
    "pcan": "PCAN_USBBUS1",
    "kvaser": "0",
    "vector": "0",
    "ixxat": "0",
    "slcan": "/dev/ttyACM0",
    "serial": "/dev/ttyUSB0",
    "seeedstudio": "/dev/ttyUSB0",
}
BITRATE_RANGE = (1_000, 10_000_000)  # [bit/s] of --bitrate (classic CAN: up to 1 Mbit/s)
BITRATE_KEYS = {"bitrate": BITRATE_RANGE, "data_bitrate": (1_000, 20_000_000)}  # CAN FD data
# python-can's flags of every bus (BusABC and its drivers): a value other than True/False
# (receive_own_messages=maybe) would be taken as true, silently
BOOL_KEYS = ("receive_own_messages", "fd", "local_loopback", "preserve_timestamps",
             "ignore_rx_error_frames", "single_handle", "is_fd")  # fmt: skip
NEEDS_CHANNEL = ("socketcan", "slcan", "serial", "seeedstudio", "socketcand")
ROUTE_FIX = (
    "add a multicast route, e.g. sudo ip route add 224.0.0.0/4 dev lo for an IPv4 group or "
    "sudo ip -6 route add ff00::/8 dev lo table local for an IPv6 group"
)
HELP_EPILOG = """\
bus examples:
  --interface virtual --channel vecu             in-process only (tests, vecu run)
  --interface udp_multicast --channel 239.74.163.2   separate processes on one host,
                                                 no root needed
  --interface socketcan --channel vcan0          Linux virtual CAN; create it with
      sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0
  --interface pcan --channel PCAN_USBBUS1 --bitrate 500000      a real adapter
without --interface, python-can's config is used (CAN_INTERFACE/CAN_CHANNEL/CAN_BITRATE,
~/.canrc or --bus-config FILE[:SECTION]); with none, the command's default bus.
"""


def add_bus_arguments(
    parser: argparse.ArgumentParser,
    default_interface: str = "virtual",
    default_channel: str = "vecu",
) -> None:
    """Add the bus options (``--interface --channel --bitrate --bus-config --bus-opt``)."""
    g = parser.add_argument_group("CAN bus")
    g.add_argument(
        "--interface",
        metavar="NAME",
        help=f"python-can interface (virtual, udp_multicast, socketcan, pcan, ...); default: "
        f"python-can's config if it names one, else {default_interface}",
    )
    g.add_argument(
        "--channel",
        metavar="CH",
        help=f"channel of the interface (e.g. vcan0, 239.74.163.2, PCAN_USBBUS1); default: "
        f"python-can's config, else {default_channel} for {default_interface}",
    )
    g.add_argument(
        "--bitrate",
        type=int_range(*BITRATE_RANGE),
        metavar="BPS",
        help=f"bitrate in bit/s, {BITRATE_RANGE[0]} .. {BITRATE_RANGE[1]}, e.g. 500000",
    )
    g.add_argument(
        "--bus-config",
        metavar="FILE[:SECTION]",
        help="python-can config file (INI) and optional section (default [default])",
    )
    g.add_argument(
        "--bus-opt",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra keyword for the python-can bus, repeatable (e.g. receive_own_messages=True)",
    )
    parser.set_defaults(_bus_default=(default_interface, default_channel))


def bus_opt(text: str) -> tuple[str, Any]:
    """``--bus-opt KEY=VALUE`` as (key, typed value): a keyword name, a flag python-can's
    buses know (``BOOL_KEYS``) True or False, a bitrate (``BITRATE_KEYS``) an integer in
    range; ``UserError`` otherwise."""
    from can.util import cast_from_string

    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise UserError(f"--bus-opt {text!r} is not KEY=VALUE; write e.g. --bus-opt fd=False")
    if not key.isidentifier():
        raise UserError(f"--bus-opt {text!r}: {key!r} is not a keyword name (letters, digits, _)")
    val = cast_from_string(raw)
    if key in BOOL_KEYS:
        if val not in (True, False) or isinstance(val, float):  # 0 and 1 are taken too
            raise UserError(f"--bus-opt {key} must be True or False, got {raw!r}")
        return key, bool(val)
    if key in BITRATE_KEYS:
        lo, hi = BITRATE_KEYS[key]
        if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
            raise UserError(f"--bus-opt {key} must be an integer in [{lo}, {hi}], got {raw!r}")
    return key, val


def _split_config(spec: str | None) -> tuple[str | None, str]:
    if not spec:
        return None, "default"
    path, section = spec, "default"
    if not Path(spec).is_file() and ":" in spec:
        path, section = spec.rsplit(":", 1)
    if not Path(path).exists():
        raise UserError(
            f"--bus-config: the file {path!r} does not exist; give a python-can INI file"
        )
    check_input(path, "--bus-config")
    return path, section


def _configured_interface(path: str | None, section: str) -> str | None:
    """The interface python-can's own sources name, in load_config's order (None: none)."""
    import can
    from can.util import load_environment_config, load_file_config

    sources = (
        can.rc,
        load_environment_config(section),
        load_environment_config(),
        load_file_config(path, section),
        load_file_config(path),
    )
    for src in sources:
        name = src.get("interface") or src.get("bustype")
        if name:
            return str(name)
    return None


def resolve_bus_config(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments for ``can.Bus`` from the options and python-can's config."""
    import can
    from can.util import load_config

    default_interface, default_channel = getattr(args, "_bus_default", ("virtual", "vecu"))
    given: dict[str, Any] = {}
    for opt in args.bus_opt or []:
        key, val = bus_opt(opt)
        given[key] = val
    for key in ("interface", "channel", "bitrate"):
        if getattr(args, key, None) is not None:
            given[key] = getattr(args, key)
    path, section = _split_config(getattr(args, "bus_config", None))
    try:
        configured = _configured_interface(path, section)
    except configparser.Error as exc:
        raise UserError(_bad_ini(path, exc)) from None
    if "interface" not in given and configured is None:
        given["interface"] = default_interface
        if "channel" not in given and default_interface == "virtual":
            given["channel"] = default_channel
    if given.get("interface") == "virtual" and "channel" not in given:
        given["channel"] = default_channel
    try:
        cfg = dict(load_config(path=path, config=given, context=section))
    except can.CanInterfaceNotImplementedError:
        raise UserError(_unknown_interface(given.get("interface"))) from None
    except configparser.Error as exc:
        raise UserError(_bad_ini(path, exc)) from None
    except (ValueError, TypeError) as exc:
        raise UserError(f"invalid CAN bus setting: {exc}; fix the option or config file") from None
    if cfg.get("channel") is None:
        cfg.pop("channel", None)
    return cfg


def _bad_ini(path: str | None, exc: configparser.Error) -> str:
    what = f"--bus-config: {path!r}" if path else "python-can's config file"
    first = str(exc).strip().splitlines()[0].rstrip(".") if str(exc).strip() else "broken"
    return (
        f"{what} is not a python-can INI file ({first}); it needs a [default] section of "
        "lines like interface = socketcan"
    )


def describe_bus(bus: can.BusABC, args: argparse.Namespace) -> str:
    """What ``open_bus(args)`` opened, for the user: the bus's own description when it has
    one, else the interface and channel it was opened with (an excerpt: a channel is any
    text the user gave)."""
    return excerpt(_describe(bus, args), 160)


def _describe(bus: can.BusABC, args: argparse.Namespace) -> str:
    info = str(getattr(bus, "channel_info", "") or "")
    if info and info.lower() not in ("unknown", "none"):
        return info
    try:
        cfg = resolve_bus_config(args)
    except UserError:
        return type(bus).__name__
    ch = cfg.get("channel")
    return f"{cfg.get('interface', type(bus).__name__)}" + (f" channel {ch}" if ch else "")


def _unknown_interface(name: Any) -> str:
    import can

    known = ", ".join(sorted(can.VALID_INTERFACES))
    return f"unknown CAN interface {name!r}; use --interface with one of: {known}"


def _explain(exc: BaseException, cfg: dict[str, Any]) -> str:
    """One sentence for a failure of ``can.Bus(**cfg)``."""
    import can

    iface = cfg.get("interface")
    ch = cfg.get("channel")
    where = f"CAN interface {iface!r}" + (f" channel {ch!r}" if ch is not None else "")
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if isinstance(exc, can.CanInterfaceNotImplementedError):
        if "Unknown interface" in text:
            return _unknown_interface(iface)
        hint = " (pip install msgpack)" if iface == "udp_multicast" and "msgpack" in text else ""
        return (
            f"the {where} cannot be used here: {text}{hint}; install its driver or "
            "choose another --interface"
        )
    if isinstance(exc, socket.gaierror):
        return (
            f"{ch!r} is not a multicast group address; give e.g. --channel 239.74.163.2 "
            "(IPv4) or --channel ff15:7079:7468:6f6e:6465:6d6f:6d63:6173 (IPv6)"
        )
    err = getattr(exc, "errno", None)
    if isinstance(exc, PermissionError) or err in (errno.EPERM, errno.EACCES):
        return (
            f"permission denied opening the {where}; run with the rights the device needs "
            "(e.g. its group, or sudo) or choose another --interface"
        )
    if iface == "socketcan":
        if err == errno.ENODEV:
            return _no_device(str(ch))
        if err == errno.EAFNOSUPPORT:
            return (
                "this kernel offers no SocketCAN (address family AF_CAN is not available); "
                "load it with: sudo modprobe can_raw vcan, or use --interface udp_multicast"
            )
        if err == errno.ENETDOWN:
            return f"CAN device {ch!r} is down; bring it up with: sudo ip link set up {ch}"
    if iface == "udp_multicast" and err in (
        errno.ENODEV, errno.ENETUNREACH, errno.EADDRNOTAVAIL, errno.EHOSTUNREACH,
    ):  # fmt: skip
        return f"no network route for the multicast group {ch!r} ({text}); {ROUTE_FIX}"
    if isinstance(exc, OSError) and "library" in text.lower():
        return f"the driver library of the {where} is missing ({text}); install the vendor driver"
    return (
        f"cannot open the {where} ({type(exc).__name__}: {text}); check the adapter, its "
        "driver and the --channel/--bus-opt settings"
    )


def _no_device(ch: str) -> str:
    kind = "vcan" if ch.startswith("vcan") else "can"
    fix = (
        f"create it with: sudo ip link add dev {ch} type vcan && sudo ip link set up {ch}"
        if kind == "vcan"
        else "plug in the adapter and bring it up with: "
        f"sudo ip link set {ch} up type can bitrate 500000"
    )
    return f"CAN device {ch!r} does not exist; {fix}"


def _netdev_missing(name: str) -> bool:
    """True if Linux lists network devices and ``name`` is not one of them."""
    return os.path.isdir("/sys/class/net") and not os.path.exists(f"/sys/class/net/{name}")


def open_bus(args: argparse.Namespace) -> can.BusABC:
    """Open the bus the options name; every failure is a ``UserError`` of one sentence."""
    import can

    cfg = resolve_bus_config(args)
    iface = cfg.get("interface")
    ch = cfg.get("channel")
    if iface in NEEDS_CHANNEL and ch in (None, ""):
        example = CHANNEL_EXAMPLES.get(str(iface), "NAME")
        raise UserError(f"the {iface} interface needs a channel; give e.g. --channel {example}")
    if iface == "socketcan" and _netdev_missing(str(ch)):
        raise UserError(_no_device(str(ch)))
    try:
        return can.Bus(**cfg)
    except Exception as exc:  # python-can drivers raise many types; each gets one sentence
        raise UserError(_explain(exc, cfg)) from None
