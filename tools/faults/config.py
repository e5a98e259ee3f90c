"""Fault configuration: which faults the ``FaultBus`` injects, how often and when.

A configuration is a seed and a list of ``Fault`` entries. It comes from a spec string
(command line) or a TOML file (``load_faults`` takes either):

    "seed=7; drop=0.01; corrupt=0.01:bits=2; flood:id=0x123,count=200,start=1,stop=6"

    seed = 7                    # TOML: the same, one table (or array of tables) per kind
    [drop]
    rate = 0.01
    [[flood]]
    id = 0x123
    count = 200

Spec items are separated by ``;``; an item is ``kind[=rate][:key=value,key=value...]``.
Keys shared by every kind:
    rate    probability per frame (frame faults), per cycle (injections, rxerror) or
            per send (txfail); 1.0 inside the window when only a window is given
    start   [s] window start on the wrapper's clock (default 0)
    stop    [s] window end, exclusive (default: never)
    ids     only frames with these IDs (``0xA0/0xA1`` in a spec, a list in TOML)
Kinds (``KINDS``) and their own keys:
    drop        the frame is lost
    delay       held for ``cycles`` ECU cycles (default 1), then delivered before that
                cycle's frames (late, still in order)
    duplicate   delivered twice in a row
    reorder     held one cycle and delivered after the next cycle's frames (overtaken)
    corrupt     ``bits`` distinct random bits of the payload flipped (default 1, at most 64:
                a classic payload has 64; a shorter payload gets all its bits at most)
    truncate    payload cut to a random shorter length (DLC 0 .. len-1)
    timestamp   the frame's bus timestamp shifted by ``jump`` seconds (default 1000, finite)
    flood       ``count`` frames (default 100) of ID ``id`` per cycle (babbling idiot);
                ``data`` = random | replay (copies of the last genuine frame of that ID)
                | zeros; ``where`` = after (behind the cycle's frames) | mixed
                (shuffled among them); ``extended`` = true for a 29-bit ID
    spoof       ``count`` frames per cycle (default 1) with one of the IDs the wrapped
                node has sent (or ``ids``), payload differing from what it sent
    error       ``count`` error frames per cycle (default 1)
    rxerror     ``recv`` raises ``can.CanOperationError`` (bus error / bus-off)
    txfail      ``send`` raises ``can.CanOperationError`` (TX buffer full)
Numbers must be finite and in range: rate in [0, 1], start < stop, cycles and count 1 ..
``MAX_COUNT``, bits 1 .. 64. ``drop`` with rate 1 on every ID and no window would drop every
frame (the ECU could not see anything): it is refused; limit it with ``ids`` or a window.
A bad spec or file raises ``common.errors.ConfigError`` with one sentence.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vecu.common.errors import ConfigError
from vecu.common.tomlread import read_toml
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import read_text

FRAME_FAULTS = ("drop", "delay", "duplicate", "reorder", "corrupt", "truncate", "timestamp")
INJECTIONS = ("flood", "spoof", "error")
BUS_FAULTS = ("rxerror", "txfail")
KINDS = FRAME_FAULTS + INJECTIONS + BUS_FAULTS
COMMON_KEYS = ("rate", "start", "stop", "ids")
OWN_KEYS = {
    "delay": ("cycles",),
    "corrupt": ("bits",),
    "timestamp": ("jump",),
    "flood": ("id", "count", "data", "where", "extended"),
    "spoof": ("count",),
    "error": ("count",),
}
FLOOD_DATA = ("random", "replay", "zeros")
MAX_COUNT = 10_000  # frames per cycle (flood, spoof, error) and cycles of delay: beyond, a hang
MAX_BITS = 64  # bits of a classic CAN payload
FLOOD_WHERE = ("after", "mixed")


@dataclass(frozen=True)
class Fault:
    """One fault: its kind, how often (rate) and when (window [start, stop) in seconds)."""

    kind: str
    rate: float = 1.0
    start: float = 0.0  # [s]
    stop: float = math.inf  # [s]
    ids: frozenset[int] | None = None
    cycles: int = 1  # delay
    bits: int = 1  # corrupt
    jump: float = 1000.0  # [s] timestamp
    id: int = -1  # flood
    count: int = 1  # flood, spoof, error: frames per cycle
    data: str = "random"  # flood
    where: str = "after"  # flood
    extended: bool = False  # flood

    def active(self, t_s: float) -> bool:
        return self.start <= t_s < self.stop

    def applies_to(self, fid: int) -> bool:
        return self.ids is None or fid in self.ids


@dataclass(frozen=True)
class FaultConfig:
    seed: int = 0
    faults: tuple[Fault, ...] = field(default_factory=tuple)

    def of(self, kind: str) -> tuple[Fault, ...]:
        return tuple(f for f in self.faults if f.kind == kind)

    def describe(self) -> str:
        return "; ".join(
            f"{f.kind} rate {f.rate:g}"
            + (f" in [{f.start:g}, {f.stop:g}) s" if f.start > 0 or f.stop < math.inf else "")
            for f in self.faults
        )


def _number(where: str, key: str, v: Any, kind: type) -> Any:
    if isinstance(v, bool) or not isinstance(v, int | float | str):
        raise ConfigError(f"{where}: {key} must be a number, got {v!r}.")
    try:
        if kind is int:
            return int(v, 0) if isinstance(v, str) else int(v)
        x = float(v)
    except (ValueError, OverflowError):
        raise ConfigError(f"{where}: {key} must be a number, got {v!r}.") from None
    if math.isnan(x) or (math.isinf(x) and key != "stop"):
        raise ConfigError(f"{where}: {key} must be a finite number, got {v!r}.")
    return x


def _ids(where: str, v: Any) -> frozenset[int]:
    items = v.split("/") if isinstance(v, str) else v if isinstance(v, list) else [v]
    return frozenset(_number(where, "ids", x, int) for x in items)


def make_fault(kind: str, params: dict[str, Any], where: str = "faults") -> Fault:
    """A validated ``Fault`` from its kind and raw parameters (spec strings or TOML values)."""
    where = f"{where}: {kind}"
    if kind not in KINDS:
        raise ConfigError(f"{where} is not a fault kind (one of {', '.join(KINDS)}).")
    allowed = COMMON_KEYS + OWN_KEYS.get(kind, ())
    f = Fault(kind=kind, count=100 if kind == "flood" else 1)
    changes: dict[str, Any] = {}
    for key, v in params.items():
        if key not in allowed:
            raise ConfigError(f"{where} has no key {key!r} (allowed: {', '.join(allowed)}).")
        if key == "ids":
            changes["ids"] = _ids(where, v)
        elif key in ("cycles", "bits", "id", "count"):
            changes[key] = _number(where, key, v, int)
        elif key in ("data", "where"):
            choices = FLOOD_DATA if key == "data" else FLOOD_WHERE
            if v not in choices:
                raise ConfigError(f"{where}: {key} must be one of {', '.join(choices)}, got {v!r}.")
            changes[key] = v
        elif key == "extended":
            if v not in (True, False, "true", "false", "1", "0"):
                raise ConfigError(f"{where}: extended must be true or false, got {v!r}.")
            changes[key] = v in (True, "true", "1")
        else:
            changes[key] = _number(where, key, v, float)
    f = replace(f, **changes)
    has_window = "start" in changes or "stop" in changes
    if kind in FRAME_FAULTS + BUS_FAULTS and "rate" not in changes and not has_window:
        raise ConfigError(f"{where} needs a rate or a window (start/stop), e.g. {kind}=0.01.")
    if not 0.0 <= f.rate <= 1.0:
        raise ConfigError(f"{where}: rate must be in [0, 1], got {f.rate}.")
    if not f.start < f.stop:
        raise ConfigError(f"{where}: start must be before stop, got [{f.start}, {f.stop}).")
    if kind == "flood" and not (0 <= f.id < (1 << 29 if f.extended else 1 << 11)):
        raise ConfigError(f"{where} needs id = a CAN ID (11-bit, or 29-bit with extended=true).")
    if f.cycles < 1 or f.bits < 1 or f.count < 1:
        raise ConfigError(f"{where}: cycles, bits and count must be at least 1.")
    if f.cycles > MAX_COUNT or f.count > MAX_COUNT:
        raise ConfigError(f"{where}: cycles and count must be at most {MAX_COUNT}.")
    if f.bits > MAX_BITS:
        raise ConfigError(
            f"{where}: bits must be 1 .. {MAX_BITS} (a classic CAN payload has 64), got {f.bits}."
        )
    if f.ids is not None and not all(0 <= i < 1 << 29 for i in f.ids):
        raise ConfigError(f"{where}: ids must be CAN IDs (0 .. 0x1FFFFFFF).")
    if kind == "drop" and f.rate >= 1.0 and f.ids is None and not has_window:
        raise ConfigError(
            f"{where}: rate 1 on every ID and at all times drops every frame, so the ECU sees "
            "nothing; limit it with ids=... or a window start=/stop=, or give a rate below 1."
        )
    return f


def parse_spec(spec: str) -> FaultConfig:
    """Parse ``"seed=7; drop=0.01; flood:id=0x123,count=200"`` (module docstring)."""
    seed = 0
    faults = []
    for raw in spec.split(";"):
        item = raw.strip()
        if not item:
            continue
        head, _, tail = item.partition(":")
        name, eq, value = head.partition("=")
        name = name.strip()
        if name == "seed":
            seed = _number("faults", "seed", value.strip(), int)
            continue
        params: dict[str, Any] = {}
        if eq:
            params["rate"] = value.strip()
        for kv in filter(None, (p.strip() for p in tail.split(","))):
            k, eq2, v = kv.partition("=")
            if not eq2:
                raise ConfigError(f"faults: {name}: {kv!r} is not key=value.")
            params[k.strip()] = v.strip()
        faults.append(make_fault(name, params))
    return FaultConfig(seed=seed, faults=tuple(faults))


def load_toml(path: str | Path) -> FaultConfig:
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"fault file {path} does not exist.")
    try:
        doc = read_toml(read_text(path, "fault file"))
    except UserError as exc:
        raise ConfigError(f"{exc}.") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"fault file {path} is not valid TOML ({exc}).") from None
    seed = _number(str(path), "seed", doc.pop("seed", 0), int)
    faults = []
    for kind, tables in doc.items():
        for t in tables if isinstance(tables, list) else [tables]:
            if not isinstance(t, dict):
                raise ConfigError(f"{path}: {kind} must be a table, e.g. [{kind}] rate = 0.01.")
            faults.append(make_fault(kind, t, str(path)))
    return FaultConfig(seed=seed, faults=tuple(faults))


def load_faults(spec: str | Path | FaultConfig | None) -> FaultConfig:
    """A ``FaultConfig`` from a spec string, a TOML path or a config (None: no faults)."""
    if spec is None:
        return FaultConfig()
    if isinstance(spec, FaultConfig):
        return spec
    text = str(spec)
    if text.endswith(".toml") or (isinstance(spec, Path)):
        return load_toml(text)
    return parse_spec(text)
