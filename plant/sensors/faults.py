"""A catalogue of sensor faults that the plant's sensor suite applies to its measurements.

A ``SensorFault`` is plain data: a ``kind``, the ``wheels`` it hits (names of
``plant.truth.WHEELS``: FL, FR, RL, RR), a kind-specific ``size``, an ``onset`` and an optional
``end`` [s] of simulated time from the run's start (active while ``onset <= t < end``; ``end``
None: to the end of the run), ``cycles`` and ``sender`` where the kind uses them.
``FaultInjector.apply(t_ns, meas)`` alters a measurement vector (``plant.sensors.slots``) in
place, after the sensor models and before the codec, so the frames stay well formed (E2E,
counters, ranges): only the ECU's integrity monitor can notice these faults. Faults compose in
the order given: each sees the measurement as the faults before it left it.

Kinds and the unit of ``size`` (``|size| <= max``; kinds without a size take none):

    kind          effect after onset                              size [unit], max
    wheel_scale   WS[w] x (1 + size)  (tire size, wear, teeth)    [-] fraction, 0.5
    wheel_drift   WS[w] x max(0, 1 + size (t - onset))            [1/s], 0.1  (a deflating tire)
    wheel_swap    the two wheels' WS and WS_QUALITY exchanged     -  (a mapping/wiring error)
    wheel_stuck   WS[w] frozen at its value at onset (quality as is)  -
    steer_offset  SWA + size                                      [deg] of steering wheel, 45
    steer_scale   SWA x (1 + size)                                [-], 0.5
    steer_sign    SWA x -1                                        -
    gyro_spike    YAW_RATE + size for ``cycles`` samples from the first at or after onset
                                                                  [rad/s], 5  (cycles 1 .. 50)
    gyro_stuck    YAW_RATE frozen at its value at onset           -
    gyro_offset   YAW_RATE + size                                 [rad/s], 1
    gyro_scale    YAW_RATE x (1 + size)                           [-], 0.5
    ax_sign       AX x -1                                         -
    ay_sign       AY x -1                                         -
    ax_offset     AX + size                                       [m/s^2], 20
    ay_offset     AY + size                                       [m/s^2], 20
    imu_yaw       IMU mounted rotated by a = size about z:        [deg], 180
                  ax' = ax cos a + ay sin a, ay' = -ax sin a + ay cos a
    delay         the slots of ``sender`` ("abs": WS and WS_QUALITY, "imu": AX, AY, YAW_RATE,
                  IMU_QUALITY, "sas": SWA, SAS_QUALITY) reported ``cycles`` samples late
                  (1 .. 50 samples of 10 ms; before that much history exists, the oldest
                  sample kept, i.e. the run's first). In lockstep a frame late by any
                  fraction of a cycle reaches the ECU one cycle later, so whole samples are
                  the unit. ``wheels`` and ``size`` are unused.

A "sample" is one call of ``apply`` (one ``SensorSuite.sample``, every 10 ms). Stuck values
and the delay's history are the injector's state: one injector per run.
``catalogue()`` names single-fault cases (onset 2 s) for a bench to iterate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from vecu.common.errors import ConfigError
from vecu.plant.sensors import slots as S

WHEELS = ("FL", "FR", "RL", "RR")  # the order of the WS slots (plant.truth.WHEELS)
WHEEL_GROUPS = {
    "front": ("FL", "FR"),
    "rear": ("RL", "RR"),
    "left": ("FL", "RL"),
    "right": ("FR", "RR"),
    "all": WHEELS,
}
SENDERS = {  # the contiguous measurement slots of each sender's frames
    "abs": (S.WS, S.WS_QUALITY + 4),
    "imu": (S.AX, S.IMU_QUALITY + 1),
    "sas": (S.SWA, S.SAS_QUALITY + 1),
}
MAX_CYCLES = 50  # [samples] of a delay or a spike (0.5 s)
ONSET_DEFAULT = 2.0  # [s] onset of the catalogue's cases


class Kind(NamedTuple):
    """What a fault kind takes: its keys beyond kind/onset/end, and its size's range."""

    keys: tuple[str, ...]  # of "wheels", "size", "cycles", "sender"
    required: tuple[str, ...]  # keys a TOML fault table must give
    size_max: float  # |size| <= size_max (0: the kind takes no size)
    unit: str  # of size, for messages


_W, _WS = ("wheels",), ("wheels", "size")
KINDS: dict[str, Kind] = {
    "wheel_scale": Kind(_WS, _WS, 0.5, "a fraction, 0.015 = 1.5 %"),
    "wheel_drift": Kind(_WS, _WS, 0.1, "1/s"),
    "wheel_swap": Kind(_W, _W, 0.0, ""),
    "wheel_stuck": Kind(_W, _W, 0.0, ""),
    "steer_offset": Kind(("size",), ("size",), 45.0, "deg of steering-wheel angle"),
    "steer_scale": Kind(("size",), ("size",), 0.5, "a fraction"),
    "steer_sign": Kind((), (), 0.0, ""),
    "gyro_spike": Kind(("size", "cycles"), ("size",), 5.0, "rad/s"),
    "gyro_stuck": Kind((), (), 0.0, ""),
    "gyro_offset": Kind(("size",), ("size",), 1.0, "rad/s"),
    "gyro_scale": Kind(("size",), ("size",), 0.5, "a fraction"),
    "ax_sign": Kind((), (), 0.0, ""),
    "ay_sign": Kind((), (), 0.0, ""),
    "ax_offset": Kind(("size",), ("size",), 20.0, "m/s^2"),
    "ay_offset": Kind(("size",), ("size",), 20.0, "m/s^2"),
    "imu_yaw": Kind(("size",), ("size",), 180.0, "deg"),
    "delay": Kind(("sender", "cycles"), ("sender", "cycles"), 0.0, ""),
}


@dataclass(frozen=True)
class SensorFault:
    """One fault: see the module docstring for each kind's ``size`` and unit."""

    kind: str
    wheels: tuple[str, ...] = ()  # of WHEELS
    size: float = 0.0  # kind-specific unit
    onset: float = 0.0  # [s] simulated time from the run's start
    end: float | None = None  # [s] exclusive; None: never
    cycles: int = 1  # [samples] gyro_spike's length, delay's lag
    sender: str = ""  # delay: "abs" | "imu" | "sas"


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check(f: SensorFault, where: str = "fault") -> None:
    """Raise ``ConfigError`` (one sentence naming the field) for a fault that cannot run."""
    if not isinstance(f, SensorFault):
        raise ConfigError(f"{where} must be a SensorFault, got {type(f).__name__}.")
    if f.kind not in KINDS:
        raise ConfigError(f"{where}: unknown kind {f.kind!r}; known kinds: {', '.join(KINDS)}.")
    k, where = KINDS[f.kind], f"{where} ({f.kind})"
    if not _number(f.onset) or f.onset < 0:
        raise ConfigError(f"{where}: onset must be a finite time >= 0 s, got {f.onset!r}.")
    if f.end is not None and (not _number(f.end) or f.end <= f.onset):
        raise ConfigError(
            f"{where}: end must be a finite time after onset ({f.onset} s), got {f.end!r}; "
            "leave it out for a fault that lasts to the end of the run."
        )
    if not _number(f.size):
        raise ConfigError(f"{where}: size must be a finite number, got {f.size!r}.")
    if "size" not in k.keys and f.size != 0:
        raise ConfigError(f"{where}: this kind takes no size; remove it (got {f.size!r}).")
    if "size" in k.keys and abs(f.size) > k.size_max:
        raise ConfigError(
            f"{where}: size must be in [-{k.size_max:g}, {k.size_max:g}] ({k.unit}), "
            f"got {f.size!r}."
        )
    if type(f.cycles) is not int:
        raise ConfigError(f"{where}: cycles must be an integer, got {f.cycles!r}.")
    if "cycles" not in k.keys and f.cycles != 1:
        raise ConfigError(f"{where}: this kind takes no cycles; remove it (got {f.cycles!r}).")
    if not 1 <= f.cycles <= MAX_CYCLES:
        raise ConfigError(
            f"{where}: cycles must be 1 .. {MAX_CYCLES} samples of 10 ms, got {f.cycles!r}."
        )
    if "sender" in k.keys and f.sender not in SENDERS:
        raise ConfigError(f"{where}: sender must be one of {', '.join(SENDERS)}, got {f.sender!r}.")
    if "sender" not in k.keys and f.sender:
        raise ConfigError(f"{where}: this kind takes no sender; remove it (got {f.sender!r}).")
    _check_wheels(f, k, where)


def _check_wheels(f: SensorFault, k: Kind, where: str) -> None:
    if not isinstance(f.wheels, tuple) or not all(isinstance(w, str) for w in f.wheels):
        raise ConfigError(f"{where}: wheels must be a tuple of wheel names, got {f.wheels!r}.")
    if "wheels" not in k.keys:
        if f.wheels:
            raise ConfigError(f"{where}: this kind takes no wheels; remove them.")
        return
    for w in f.wheels:
        if w not in WHEELS:
            raise ConfigError(
                f"{where}: unknown wheel {w!r} in wheels; use {', '.join(WHEELS)} "
                f"(or in TOML the words {', '.join(WHEEL_GROUPS)})."
            )
    if len(set(f.wheels)) != len(f.wheels):
        raise ConfigError(f"{where}: wheels names a wheel twice: {list(f.wheels)}.")
    if f.kind == "wheel_swap" and len(f.wheels) != 2:
        raise ConfigError(f"{where}: wheels must name exactly 2 wheels to swap, got {f.wheels}.")
    if not f.wheels:
        raise ConfigError(f"{where}: wheels must name at least one of {', '.join(WHEELS)}.")


# -- the injector: one small operation per fault ----------------------------------------------


class _Op:
    """A fault's window ``[onset_ns, end_ns)``; subclasses alter ``meas`` inside it."""

    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        self.onset_ns = round(f.onset * 1e9)
        self.end_ns = round(f.end * 1e9) if f.end is not None else None
        self.slots = slots

    def active(self, t_ns: int) -> bool:
        return t_ns >= self.onset_ns and (self.end_ns is None or t_ns < self.end_ns)

    def __call__(self, t_ns: int, meas: np.ndarray) -> None:
        if self.active(t_ns):
            self.alter(t_ns, meas)

    def alter(self, t_ns: int, meas: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class _Scale(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...], factor: float) -> None:
        super().__init__(f, slots)
        self.factor = factor

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        for i in self.slots:
            meas[i] *= self.factor


class _Offset(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...], add: float) -> None:
        super().__init__(f, slots)
        self.add = add

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        for i in self.slots:
            meas[i] += self.add


class _Drift(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        super().__init__(f, slots)
        self.rate = f.size  # [1/s]

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        # clipped at 0: a wheel speed is unsigned (a deflating tire never turns backwards)
        factor = max(0.0, 1.0 + self.rate * ((t_ns - self.onset_ns) * 1e-9))
        for i in self.slots:
            meas[i] *= factor


class _Swap(_Op):
    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        a, b = self.slots
        meas[a], meas[b] = meas[b], meas[a]
        qa, qb = a + S.WS_QUALITY, b + S.WS_QUALITY
        meas[qa], meas[qb] = meas[qb], meas[qa]


class _Stuck(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        super().__init__(f, slots)
        self.held = np.full(len(slots), np.nan)
        self.holding = False

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        if not self.holding:  # the first sample at or after onset
            for j, i in enumerate(self.slots):
                self.held[j] = meas[i]
            self.holding = True
        for j, i in enumerate(self.slots):
            meas[i] = self.held[j]


class _Spike(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        super().__init__(f, slots)
        self.add, self.left = f.size, f.cycles  # samples still to spike

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        if self.left > 0:
            self.left -= 1
            meas[S.YAW_RATE] += self.add


class _Rotate(_Op):
    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        super().__init__(f, slots)
        a = math.radians(f.size)
        self.c, self.s = math.cos(a), math.sin(a)

    def alter(self, t_ns: int, meas: np.ndarray) -> None:
        ax, ay = meas[S.AX], meas[S.AY]
        meas[S.AX] = ax * self.c + ay * self.s
        meas[S.AY] = -ax * self.s + ay * self.c


class _Delay(_Op):
    """Keeps the last ``cycles + 1`` samples of the sender's slots, before and after onset."""

    def __init__(self, f: SensorFault, slots: tuple[int, ...]) -> None:
        super().__init__(f, slots)
        self.lo, self.hi = SENDERS[f.sender]
        self.lag = f.cycles
        self.ring = np.empty((f.cycles + 1, self.hi - self.lo))
        self.n = 0  # samples recorded

    def __call__(self, t_ns: int, meas: np.ndarray) -> None:
        size = self.lag + 1
        self.ring[self.n % size] = meas[self.lo : self.hi]
        if self.active(t_ns):
            meas[self.lo : self.hi] = self.ring[max(self.n - self.lag, 0) % size]
        self.n += 1


def _compile(f: SensorFault) -> _Op:
    ws = tuple(S.WS + WHEELS.index(w) for w in f.wheels)
    k = f.kind
    if k == "wheel_scale":
        return _Scale(f, ws, 1.0 + f.size)
    if k == "wheel_drift":
        return _Drift(f, ws)
    if k == "wheel_swap":
        return _Swap(f, ws)
    if k == "wheel_stuck":
        return _Stuck(f, ws)
    if k == "gyro_stuck":
        return _Stuck(f, (S.YAW_RATE,))
    if k == "gyro_spike":
        return _Spike(f, (S.YAW_RATE,))
    if k == "imu_yaw":
        return _Rotate(f, (S.AX, S.AY))
    if k == "delay":
        return _Delay(f, ())
    slot = {"steer": S.SWA, "gyro": S.YAW_RATE, "ax": S.AX, "ay": S.AY}[k.split("_")[0]]
    if k.endswith("_sign"):
        return _Scale(f, (slot,), -1.0)
    if k.endswith("_scale"):
        return _Scale(f, (slot,), 1.0 + f.size)
    add = math.radians(f.size) if k == "steer_offset" else f.size
    return _Offset(f, (slot,), add)


class FaultInjector:
    """Applies ``faults`` in order to each sample; holds the stuck values and delay rings."""

    def __init__(self, faults: tuple[SensorFault, ...]) -> None:
        self.faults = tuple(faults)
        for i, f in enumerate(self.faults):
            check(f, f"faults[{i}]")
        self._ops = tuple(_compile(f) for f in self.faults)

    def apply(self, t_ns: int, meas: np.ndarray) -> None:
        """Alter the measurement vector ``meas`` of the sample at ``t_ns`` [ns] in place."""
        for op in self._ops:
            op(t_ns, meas)


def catalogue() -> dict[str, tuple[SensorFault, ...]]:
    """Named single-fault cases, each from 2 s on, for a bench to iterate."""
    t0 = ONSET_DEFAULT
    cases: dict[str, SensorFault] = {}
    for pct in (0.5, 1.5, 3, 10):
        cases[f"wheel_scale_RR_{pct:g}pct"] = SensorFault("wheel_scale", ("RR",), pct / 100, t0)
    cases["wheel_scale_rear_3pct"] = SensorFault("wheel_scale", WHEEL_GROUPS["rear"], 0.03, t0)
    cases["wheel_scale_all_3pct"] = SensorFault("wheel_scale", WHEELS, 0.03, t0)
    # a deflating tire rolls on a shrinking radius: its wheel turns faster, +0.5 %/s
    cases["wheel_drift_RR"] = SensorFault("wheel_drift", ("RR",), 0.005, t0)
    cases["wheel_swap_FL_RL"] = SensorFault("wheel_swap", ("FL", "RL"), onset=t0)
    cases["wheel_stuck_FL"] = SensorFault("wheel_stuck", ("FL",), onset=t0)
    for deg in (0.5, 3, 5):
        cases[f"steer_offset_{deg:g}deg"] = SensorFault("steer_offset", size=deg, onset=t0)
    cases["steer_scale_10pct"] = SensorFault("steer_scale", size=0.1, onset=t0)
    cases["steer_sign"] = SensorFault("steer_sign", onset=t0)
    cases["gyro_spike_1rad"] = SensorFault("gyro_spike", size=1.0, onset=t0)
    cases["gyro_stuck"] = SensorFault("gyro_stuck", onset=t0)
    cases["gyro_offset_5deg"] = SensorFault("gyro_offset", size=math.radians(5.0), onset=t0)
    cases["gyro_scale_10pct"] = SensorFault("gyro_scale", size=0.1, onset=t0)
    for axis in ("ax", "ay"):
        cases[f"{axis}_sign"] = SensorFault(f"{axis}_sign", onset=t0)
        cases[f"{axis}_offset_1"] = SensorFault(f"{axis}_offset", size=1.0, onset=t0)
    cases["imu_yaw_5deg"] = SensorFault("imu_yaw", size=5.0, onset=t0)
    for sender in ("imu", "sas", "abs"):
        cases[f"delay_{sender}_1"] = SensorFault("delay", onset=t0, cycles=1, sender=sender)
    return {name: (f,) for name, f in cases.items()}
