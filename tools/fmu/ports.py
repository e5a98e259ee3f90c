"""The FMU's variables, read from the DBC files: what a co-simulation master connects.

Two port sets, both through the same ECU cycle (``tools.fmu.slave``):

signal level, named ``MESSAGE.SIGNAL`` as in the DBC, in the DBC's SI unit:
    inputs   every data signal of the input DBC (wheel speeds, their QUALITY, AX, AY,
             YAW_RATE, IMU_QUALITY, SWA, SAS_QUALITY): Real, or Integer for a unitless
             signal of LSB 1 (the qualities)
    outputs  every data signal of the output DBC as the ECU sent it, decoded from its frame
             (quantized: what a receiver on the bus reads); a Real sent as its invalid raw
             is NaN, an Integer keeps its invalid raw; a signal with an invalid raw has a
             Boolean ``MESSAGE.SIGNAL_VALID`` beside it (false when sent invalid)
bus level, named ``bus.MESSAGE.byteN`` (N = 0 .. length - 1) and ``bus.MESSAGE.count``:
    inputs   per input message its payload bytes (Integer 0..255) and a frame counter: the
             master increments ``count`` when it puts a new frame in the bytes
    outputs  per output message the payload bytes the ECU sent (E2E-protected as on the
             bus) and the number of frames it sent

Nothing here runs the ECU: the build, the slave and the docs read the same table.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.ecu.com.layout import F_OFFSET, F_SCALE, KIND_DATA, S_HAS_INVALID, S_INVALID, S_KIND
from vecu.ecu.runtime.iomap import REQUIRED_INPUTS, REQUIRED_OUTPUTS

REAL, INTEGER, BOOLEAN = "Real", "Integer", "Boolean"
INPUT, OUTPUT = "input", "output"
COUNT = -1  # ``Port.byte`` of a bus frame counter
VALID_SUFFIX = "_VALID"
BUS_PREFIX = "bus."


@dataclass(frozen=True)
class Port:
    """One FMI variable of the signal or bus port set."""

    name: str
    kind: str  # REAL | INTEGER | BOOLEAN
    causality: str  # INPUT | OUTPUT
    unit: str  # the DBC's unit, "" if none
    description: str
    message: int  # message index in its codec
    slot: int = -1  # signal ports: the signal's slot in its codec
    byte: int | None = None  # bus ports: the byte, or COUNT; None for signal ports
    validity: bool = False  # the Boolean ``_VALID`` beside an output signal

    @property
    def is_bus(self) -> bool:
        return self.byte is not None


def input_codec(path: str | Path | None = None) -> Codec:
    return Codec.from_dbc(path or dbc.path(dbc.INPUTS), required=REQUIRED_INPUTS)


def output_codec(path: str | Path | None = None) -> Codec:
    return Codec.from_dbc(path or dbc.path(dbc.OUTPUTS), required=REQUIRED_OUTPUTS)


def is_integer_signal(codec: Codec, k: int) -> bool:
    """A unitless signal of LSB 1 and offset 0 (a quality, a flag, a counter)."""
    lay = codec.layout
    return not lay.units[k] and lay.sig_f[k, F_SCALE] == 1.0 and lay.sig_f[k, F_OFFSET] == 0.0


def _first_sentence(text: str) -> str:
    text = " ".join(text.split())
    cut = text.find(". ")
    return text if cut < 0 else text[: cut + 1]


def signal_ports(codec: Codec, causality: str) -> list[Port]:
    """One port per data signal of ``codec`` (and its ``_VALID`` for outputs)."""
    lay = codec.layout
    ports = []
    for mi, msg in enumerate(codec.message_names):
        for k in codec.message_slots(mi):
            if lay.sig_i[k, S_KIND] != KIND_DATA:
                continue
            name = f"{msg}.{lay.signal_names[k][1]}"
            kind = INTEGER if is_integer_signal(codec, k) else REAL
            text = _first_sentence(lay.comments[k])
            ports.append(Port(name, kind, causality, lay.units[k], text, mi, k))
            if causality == OUTPUT and lay.sig_i[k, S_HAS_INVALID]:
                raw = int(lay.sig_i[k, S_INVALID])
                ports.append(
                    Port(
                        name + VALID_SUFFIX,
                        BOOLEAN,
                        OUTPUT,
                        "",
                        f"false when {name} was sent as its invalid raw {raw}",
                        mi,
                        k,
                        validity=True,
                    )
                )
    return ports


def bus_ports(codec: Codec, causality: str) -> list[Port]:
    """Per message its payload bytes and a frame counter."""
    ports = []
    verb = "received" if causality == INPUT else "sent"
    for mi, msg in enumerate(codec.message_names):
        fid = int(codec.frame_id[mi])
        for b in range(int(codec.length[mi])):
            ports.append(
                Port(
                    f"{BUS_PREFIX}{msg}.byte{b}",
                    INTEGER,
                    causality,
                    "",
                    f"payload byte {b} (0..255) of frame 0x{fid:03X}",
                    mi,
                    byte=b,
                )
            )
        what = (
            "increment when a new frame is in the bytes"
            if causality == INPUT
            else f"frames {verb} by the ECU"
        )
        ports.append(
            Port(
                f"{BUS_PREFIX}{msg}.count",
                INTEGER,
                causality,
                "",
                f"frame counter of 0x{fid:03X}: {what}",
                mi,
                byte=COUNT,
            )
        )
    return ports


@dataclass(frozen=True)
class PortTable:
    """Every port of the FMU, by set and direction."""

    signal_inputs: list[Port]
    bus_inputs: list[Port]
    signal_outputs: list[Port]
    bus_outputs: list[Port]

    @property
    def all(self) -> list[Port]:
        return self.signal_inputs + self.bus_inputs + self.signal_outputs + self.bus_outputs


def port_table(inputs: Codec, outputs: Codec) -> PortTable:
    return PortTable(
        signal_ports(inputs, INPUT),
        bus_ports(inputs, INPUT),
        signal_ports(outputs, OUTPUT),
        bus_ports(outputs, OUTPUT),
    )
