"""When each sender's frame goes on the bus: a phase after its sample instant, and a jitter.

On a real bus every sender has its own phase: the IMU's and the steering sensor's frames of
an instant come a few ms after the ABS frame of that instant, each with its own jitter
(their ECUs' tasks, the bus arbitration). A sensor file sets it per sender:

    [schedule.imu]          # the IMU's frame (IMU_ACCEL_YAW)
    phase_ms = 2.0          # [ms] sent this long after the instant its values were sampled
    jitter_ms = 0.5         # [ms] bound of each frame's jitter about the phase (<= phase_ms)
    jitter = "uniform"      # uniform on [-jitter_ms, +jitter_ms], or "gaussian"

Senders: ``abs`` (WHEEL_SPEED_FRONT and WHEEL_SPEED_REAR), ``imu`` (IMU_ACCEL_YAW), ``sas``
(STEERING_ANGLE). The sensors are sampled together at the message's slot instant
``k * cycle`` (as today); a frame with a phase is encoded then (its values, its E2E counter)
and sent ``phase + jitter_k`` later, so the phase is also the age of its values on arrival (a
sender's latency), and the values are those of the run without a schedule, bit for bit.
``gaussian``: sigma = jitter_ms / 3, clipped at +-jitter_ms (0.27 % of the draws). The jitter
draws are seeded from the run's seed (``numpy.random.SeedSequence(seed, spawn_key=(3, i))``
for the i-th input message; the sensors use spawn keys 0-2, so their noise does not change),
integer ns, drawn ``BLOCK`` at a time into preallocated buffers. Without a ``[schedule]``
table nothing changes: every frame leaves at its slot instant (traffic logs byte-identical).
A frame never leaves before its sample (``jitter_ms <= phase_ms``) nor after the next one
(``phase_ms + jitter_ms`` below the message's DBC cycle, checked by the broadcaster).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.jit import kernel

NS_PER_MS = 1_000_000
JITTER_KINDS = ("uniform", "gaussian")
J_NONE, J_UNIFORM, J_GAUSSIAN = 0, 1, 2  # jitter kind codes of the broadcaster's table
SENDERS: dict[str, tuple[str, ...]] = {  # sender -> its input messages (vecu_inputs.dbc)
    "abs": ("WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR"),
    "imu": ("IMU_ACCEL_YAW",),
    "sas": ("STEERING_ANGLE",),
}
SPAWN_KEY = 3  # the schedule's seed stream (the sensor suite spawns 0, 1, 2)
BLOCK = 1024  # jitter draws per message made at once
NO_DUE = np.iinfo(np.int64).max  # [ns] nothing held
MAX_PHASE_MS = 1000.0  # [ms] beyond any cycle time (the broadcaster checks the real one)


@dataclass(frozen=True)
class SendTiming:
    """One sender's frames: sent ``phase_ms`` (+ jitter) after their sample instant."""

    phase_ms: float = 0.0  # [ms] after the sample instant
    jitter_ms: float = 0.0  # [ms] bound of the jitter about the phase
    jitter: str = "uniform"  # "uniform" | "gaussian" (sigma = jitter_ms / 3, clipped)

    @property
    def phase_ns(self) -> int:
        return round(self.phase_ms * NS_PER_MS)

    @property
    def jitter_ns(self) -> int:
        return round(self.jitter_ms * NS_PER_MS)

    @property
    def kind(self) -> int:
        """J_NONE without jitter, else J_UNIFORM or J_GAUSSIAN."""
        if self.jitter_ns == 0:
            return J_NONE
        return J_UNIFORM if self.jitter == "uniform" else J_GAUSSIAN


@dataclass(frozen=True)
class Schedule:
    """The senders' timings; the default sends every frame at its slot instant."""

    abs: SendTiming = field(default_factory=SendTiming)
    imu: SendTiming = field(default_factory=SendTiming)
    sas: SendTiming = field(default_factory=SendTiming)

    def by_message(self) -> dict[str, SendTiming]:
        """Input message name -> its sender's timing."""
        return {m: getattr(self, s) for s, msgs in SENDERS.items() for m in msgs}

    @property
    def is_default(self) -> bool:
        return all(getattr(self, s) == SendTiming() for s in SENDERS)


def parse_schedule(data: Any, where: str) -> Schedule:
    """The ``[schedule]`` table of a sensor file: ``[schedule.abs|imu|sas]`` sub-tables with
    ``phase_ms``, ``jitter_ms``, ``jitter``; raises ``ConfigError`` (one sentence)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: schedule must be a table of senders ({', '.join(SENDERS)}).")
    out = {}
    keys = [f.name for f in fields(SendTiming)]
    for sender, t in data.items():
        at = f"{where}: schedule.{sender}"
        if sender not in SENDERS:
            raise ConfigError(
                f"{where}: unknown sender {sender!r} in [schedule]; senders: {', '.join(SENDERS)}."
            )
        if not isinstance(t, dict):
            raise ConfigError(f"{at} must be a table of {', '.join(keys)}.")
        for key, val in t.items():
            if key not in keys:
                raise ConfigError(f"{at}: unknown key {key!r}; keys: {', '.join(keys)}.")
            if key == "jitter":
                if val not in JITTER_KINDS:
                    raise ConfigError(
                        f"{at}: jitter must be one of {', '.join(JITTER_KINDS)}, got {val!r}."
                    )
                continue
            ok = isinstance(val, int | float) and not isinstance(val, bool)
            if not ok or not math.isfinite(val) or not 0.0 <= val <= MAX_PHASE_MS:
                raise ConfigError(
                    f"{at}: {key} must be a number of ms in [0, {MAX_PHASE_MS:g}], got {val!r}."
                )
        timing = SendTiming(
            float(t.get("phase_ms", 0.0)),
            float(t.get("jitter_ms", 0.0)),
            str(t.get("jitter", "uniform")),
        )
        if timing.jitter_ms > timing.phase_ms:
            raise ConfigError(
                f"{at}: jitter_ms ({timing.jitter_ms:g}) must not exceed phase_ms "
                f"({timing.phase_ms:g}): a frame cannot leave before its values are sampled."
            )
        out[sender] = timing
    return Schedule(**out)


class JitterPool:
    """Preallocated jitter draws [ns] per scheduled entry, refilled in place, seeded.

    ``draws[e, pos[e]]`` is entry e's next jitter (0 for entries without jitter); the
    broadcaster's kernel takes it and advances ``pos``; ``refill()`` draws the next block of
    every entry that used its block up.
    """

    def __init__(self, seed: int, kinds: list[int], bounds_ns: list[int]) -> None:
        n = len(kinds)
        self.kinds, self.bounds = kinds, bounds_ns
        self.draws = np.zeros((n, BLOCK), dtype=np.int64)
        self.pos = np.zeros(n, dtype=np.int64)
        self._u = np.zeros(BLOCK)
        self._rng = [
            np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SPAWN_KEY, e)))
            if kinds[e] != J_NONE
            else None
            for e in range(n)
        ]
        for e in range(n):
            self._fill(e)

    def _fill(self, e: int) -> None:
        rng, u, b = self._rng[e], self._u, float(self.bounds[e])
        if rng is None:
            return
        if self.kinds[e] == J_UNIFORM:
            rng.random(out=u)  # [0, 1)
            u *= 2.0 * b
            u -= b
        else:
            rng.standard_normal(out=u)
            u *= b / 3.0
            np.clip(u, -b, b, out=u)
        np.rint(u, out=u)
        self.draws[e, :] = u
        self.pos[e] = 0

    def refill(self) -> None:
        for e in np.flatnonzero(self.pos >= BLOCK).tolist():
            self._fill(e)


@kernel
def hold_due(t_ns, due, nd, cycle, phase, delay, jit, jpos, held, now, sent, st) -> int:
    """Of the ``nd`` entries in ``due`` (their slots due at ``t_ns``): those without a delay
    into ``now`` (sent at once, in order; returns how many), the others held until their
    slot + ``delay`` + the next jitter draw (``held``; one due at or before ``t_ns`` goes into
    ``now`` too). ``st[0]``: the earliest held frame; ``st[1]``: 1 when an entry used its last
    jitter draw. A held frame is not in ``sent`` until it leaves."""
    nn = 0
    for i in range(nd):
        e = due[i]
        d = delay[e]
        if d == 0:
            now[nn] = e
            nn += 1
            continue
        k = jpos[e]
        d += jit[e, k]
        jpos[e] = k + 1
        if k + 1 >= jit.shape[1]:
            st[1] = 1
        slot = (t_ns - phase[e]) // cycle[e] * cycle[e] + phase[e]
        if slot + d <= t_ns:
            now[nn] = e
            nn += 1
        else:
            held[e] = slot + d
            sent[e] -= 1
    nxt = NO_DUE
    for e in range(held.shape[0]):
        if held[e] < nxt:
            nxt = held[e]
    st[0] = nxt
    return nn


@kernel
def held_due(t_ns, held, out, sent, st) -> int:
    """The held frames due at or before ``t_ns`` into ``out`` (entry order), released and
    counted in ``sent``; ``st[0]``: the earliest frame still held."""
    n = 0
    nxt = NO_DUE
    for e in range(held.shape[0]):
        if held[e] <= t_ns:
            out[n] = e
            n += 1
            held[e] = NO_DUE
            sent[e] += 1
        elif held[e] < nxt:
            nxt = held[e]
    st[0] = nxt
    return n


class HeldFrames:
    """The broadcaster's held frames: per entry its send phase, jitter and release time.

    ``names``, ``is_input`` and ``cycle_ns`` are the broadcaster's entries; only input
    messages have a sender (truth frames always leave at their slot). ``hold`` takes the
    entries whose slots are due, ``release`` the held frames whose time has come; both write
    the entries to send now into ``now``.
    """

    def __init__(
        self,
        schedule: Schedule,
        seed: int,
        names: list[str],
        is_input: list[bool],
        cycle_ns: list[int],
    ) -> None:
        timing = schedule.by_message()
        n = len(names)
        t = [timing.get(name) if is_input[e] else None for e, name in enumerate(names)]
        self.delay_ns = [x.phase_ns if x else 0 for x in t]  # [ns] send phase after the slot
        self.jitter_ns = [x.jitter_ns if x else 0 for x in t]  # [ns] bound of the jitter
        for e, (d, j) in enumerate(zip(self.delay_ns, self.jitter_ns, strict=True)):
            if d + j >= cycle_ns[e]:
                raise ConfigError(
                    f"schedule: phase_ms + jitter_ms of {names[e]} must stay below its cycle "
                    f"of {cycle_ns[e] / 1e6:g} ms, got {d / 1e6:g} + {j / 1e6:g} ms."
                )
        self.active = any(self.delay_ns)
        self._delay = np.array(self.delay_ns, dtype=np.int64)
        self._held = np.full(n, NO_DUE, dtype=np.int64)  # [ns] when each held frame leaves
        self.now = np.zeros(n, dtype=np.int64)  # entries to send at this instant
        self._st = np.zeros(2, dtype=np.int64)  # [earliest held, refill flag]
        self._st[0] = NO_DUE
        self.pool = JitterPool(seed, [x.kind if x else J_NONE for x in t], self.jitter_ns)

    @property
    def next_ns(self) -> int:
        """[ns] when the earliest held frame leaves (NO_DUE: none held)."""
        return int(self._st[0])

    def hold(self, t_ns, due, nd, cycle, phase, sent) -> int:
        p, st = self.pool, self._st
        nn = hold_due(t_ns, due, nd, cycle, phase, self._delay, p.draws, p.pos, self._held,
                      self.now, sent, st)  # fmt: skip
        if st[1]:
            p.refill()
            st[1] = 0
        return nn

    def release(self, t_ns: int, sent) -> int:
        return held_due(t_ns, self._held, self.now, sent, self._st)
