"""``FaultBus``: a seeded fault-injecting ``can.BusABC`` that wraps another bus.

    bus = FaultBus(inner, "seed=3; drop=0.01; corrupt=0.01")
    ecu = ObserverEcu(bus)                  # or EmbeddedRun(..., bus_wrapper=bus_wrapper(spec))
    bus.injected                            # {"drop": 412, "corrupt": 398, ...}

Receive side, in batches that follow the ECU's drain (the ECU reads until ``recv``
returns None once per cycle): the first ``recv`` of a cycle starts it (``cycle`` += 1),
pulls every frame waiting on the inner bus, applies the frame faults to each
(``faults.config.FRAME_FAULTS``, in the order drop, delay, reorder, corrupt, truncate,
timestamp, duplicate), adds that
cycle's injections (flood, spoof, error frames) and the held frames now due, and
then serves the batch one frame per ``recv``; the ``None`` that ends the batch ends
the cycle. A ``rxerror`` raises instead of starting the batch (the frames stay on the
inner bus for the next cycle). Send side: ``txfail`` raises ``can.CanOperationError``
instead of sending; the frames sent per cycle are counted (``tx_per_cycle``, a
histogram) so a test can check the node never sends more than its schedule allows.

Time (fault windows): ``clock()`` [ns] since its first reading if given, else cycles *
``period_ns`` (lockstep and real-time ECUs both drain once per cycle). The bus cannot
move the ECU's clock (the ECU stamps frames with its own cycle time); see
``tools.faults.clock`` for a jumping clock.

Determinism: one ``random.Random(seed)``; the same frames in give the same faults out.
Everything injected is counted per kind (``injected``) and per (kind, ID)
(``injected_by_id``) so tests can compare with the ECU's counters.
"""

from __future__ import annotations

import random
from collections import Counter, deque
from collections.abc import Callable

import can

from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.faults.config import KINDS, Fault, FaultConfig, load_faults


def _copy(msg: can.Message, data: bytes | bytearray | None = None) -> can.Message:
    return can.Message(
        timestamp=msg.timestamp,
        arbitration_id=msg.arbitration_id,
        is_extended_id=msg.is_extended_id,
        is_remote_frame=msg.is_remote_frame,
        is_error_frame=msg.is_error_frame,
        is_fd=msg.is_fd,
        channel=msg.channel,
        dlc=len(msg.data) if data is None else len(data),
        data=bytes(msg.data) if data is None else bytes(data),
        check=False,
    )


class FaultBus(can.BusABC):
    """Wraps ``inner``; injects the faults of ``faults`` (spec string, TOML path, config)."""

    def __init__(
        self,
        inner: can.BusABC,
        faults: str | FaultConfig | None = None,
        seed: int | None = None,
        clock: Callable[[], int] | None = None,
        period_ns: int = ECU_CYCLE_NS,
        max_pull: int = 100_000,
    ) -> None:
        self.inner = inner
        self.config = load_faults(faults)
        self.rng = random.Random(self.config.seed if seed is None else seed)
        self.clock = clock
        self._t0: int | None = None
        self.period_ns = int(period_ns)
        self.max_pull = max_pull
        self.channel_info = f"faults({getattr(inner, 'channel_info', inner)})"
        cfg = self.config
        self._frame = [f for f in cfg.faults if f.kind in ("drop", "delay", "reorder")]
        self._mutate = [f for f in cfg.faults if f.kind in ("corrupt", "truncate", "timestamp")]
        self._dup = cfg.of("duplicate")
        self._flood, self._spoof, self._error = cfg.of("flood"), cfg.of("spoof"), cfg.of("error")
        self._rxerr, self._txfail = cfg.of("rxerror"), cfg.of("txfail")
        self.cycle = -1  # index of the current cycle (drain); -1 before the first
        self.injected: dict[str, int] = dict.fromkeys(KINDS, 0)
        self.injected_by_id: Counter = Counter()
        self.frames_in = 0  # frames taken from the inner bus
        self.frames_out = 0  # frames handed to the reader (faulted and injected)
        self._tx_hist: Counter = Counter()  # {frames sent in a cycle: cycles}
        self._tx_now = 0
        self._out: deque = deque()
        self._held: list[tuple[int, int, can.Message]] = []  # (due cycle, order, msg)
        self._late: list[can.Message] = []  # reordered: after the next cycle's frames
        self._last: dict[int, bytes] = {}  # last genuine payload per ID (replay floods)
        self._sent: dict[int, bytes] = {}  # last payload sent per ID (spoofing)
        self._in_batch = False
        self._order = 0
        super().__init__(channel=self.channel_info)
        # the wrapper owns no OS resource: whoever owns the inner bus shuts that down
        # (EmbeddedRun shuts its own buses), so python-can need not warn about this one
        self._is_shutdown = True

    # --- time --------------------------------------------------------------------------
    def now_ns(self) -> int:
        if self.clock is not None:  # relative to the first reading: windows start at 0
            now = self.clock()
            if self._t0 is None:
                self._t0 = now
            return now - self._t0
        return max(self.cycle, 0) * self.period_ns

    def _count(self, kind: str, fid: int, n: int = 1) -> None:
        self.injected[kind] += n
        self.injected_by_id[(kind, fid)] += n

    def _hit(self, f: Fault, t_s: float) -> bool:
        return f.active(t_s) and (f.rate >= 1.0 or self.rng.random() < f.rate)

    # --- receive -----------------------------------------------------------------------
    def _recv_internal(self, timeout: float | None):
        if not self._in_batch:
            self._start_batch(timeout)
        if self._out:
            self.frames_out += 1
            return self._out.popleft(), False
        self._in_batch = False
        return None, False

    def _start_batch(self, timeout: float | None) -> None:
        if self.cycle >= 0:
            self._tx_hist[self._tx_now] += 1
        self._tx_now = 0
        self.cycle += 1
        t_s = self.now_ns() * 1e-9
        for f in self._rxerr:
            if self._hit(f, t_s):
                self._count("rxerror", -1)
                raise can.CanOperationError("injected bus error (rxerror)")
        self._in_batch = True
        frames = []
        inner = self.inner
        for _ in range(self.max_pull):
            m = inner.recv(0.0)
            if m is None:
                break
            frames.append(m)
        out = self._out
        due = [h for h in self._held if h[0] <= self.cycle]
        if due:
            self._held = [h for h in self._held if h[0] > self.cycle]
            out.extend(m for _, _, m in sorted(due, key=lambda h: (h[0], h[1])))
        late, self._late = self._late, []
        if not frames and not out and not late and timeout != 0.0 and timeout is not None:
            m = inner.recv(timeout)
            if m is not None:
                frames.append(m)
        self.frames_in += len(frames)
        for m in frames:
            self._one(m, t_s, out)
        out.extend(late)
        self._inject(t_s, out)

    def _one(self, m: can.Message, t_s: float, out: deque) -> None:
        fid = m.arbitration_id
        if self._flood and not m.is_error_frame:
            self._last[fid] = bytes(m.data)
        for f in self._frame:
            if f.applies_to(fid) and self._hit(f, t_s):
                self._count(f.kind, fid)
                # held frames are copied: a sender may reuse its Message objects
                if f.kind == "delay":
                    self._order += 1
                    self._held.append((self.cycle + f.cycles, self._order, _copy(m)))
                elif f.kind == "reorder":
                    self._late.append(_copy(m))
                return  # dropped or held
        for f in self._mutate:
            if not f.applies_to(fid) or not self._hit(f, t_s):
                continue
            n = len(m.data)
            if f.kind == "timestamp":
                m = _copy(m)
                m.timestamp += f.jump
            elif n == 0:
                continue
            elif f.kind == "corrupt":
                data = bytearray(m.data)
                for bit in self.rng.sample(range(8 * n), min(f.bits, 8 * n)):
                    data[bit // 8] ^= 1 << (bit % 8)
                m = _copy(m, data)
            else:  # truncate
                m = _copy(m, bytes(m.data[: self.rng.randrange(n)]))
            self._count(f.kind, fid)
        out.append(m)
        for f in self._dup:
            if f.applies_to(fid) and self._hit(f, t_s):
                self._count("duplicate", fid)
                out.append(_copy(m))

    def _inject(self, t_s: float, out: deque) -> None:
        rng = self.rng
        for f in self._flood:
            if not self._hit(f, t_s):
                continue
            src = self._last.get(f.id)
            frames = []
            for _ in range(f.count):
                if f.data == "replay" and src is not None:
                    data = src
                elif f.data == "random":
                    data = rng.randbytes(8)
                else:
                    data = bytes(8)
                frames.append(
                    can.Message(arbitration_id=f.id, is_extended_id=f.extended, data=data)
                )
            self._count("flood", f.id, f.count)
            if f.where == "after":
                out.extend(frames)
            else:
                mixed = list(out)
                for fr in frames:
                    mixed.insert(rng.randrange(len(mixed) + 1), fr)
                out.clear()
                out.extend(mixed)
        for f in self._spoof:
            if not self._hit(f, t_s):
                continue
            ids = sorted(f.ids) if f.ids else sorted(self._sent)
            for _ in range(f.count if ids else 0):
                fid = ids[rng.randrange(len(ids))]
                data = bytearray(self._sent.get(fid, bytes(8)))
                data[rng.randrange(len(data))] ^= 1 + rng.randrange(255)  # never our bytes
                out.append(can.Message(arbitration_id=fid, is_extended_id=False, data=data))
                self._count("spoof", fid)
        for f in self._error:
            if self._hit(f, t_s):
                for _ in range(f.count):
                    out.append(can.Message(is_error_frame=True, arbitration_id=0x20000000))
                self._count("error", -1, f.count)

    # --- send --------------------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        t_s = self.now_ns() * 1e-9
        for f in self._txfail:
            if f.applies_to(msg.arbitration_id) and self._hit(f, t_s):
                self._count("txfail", msg.arbitration_id)
                raise can.CanOperationError("Transmit buffer full (injected txfail)")
        self.inner.send(msg, timeout)
        self._tx_now += 1
        if self._spoof:
            self._sent[msg.arbitration_id] = bytes(msg.data)

    # --- the rest ----------------------------------------------------------------------
    @property
    def tx_per_cycle(self) -> Counter:
        """Histogram {frames sent in one cycle: number of cycles}, the current cycle included.

        A cycle runs from one drain to the next; a drain cut short (stage overflow) makes
        two cycles look like one.
        """
        hist = Counter(self._tx_hist)
        if self.cycle >= 0:
            hist[self._tx_now] += 1
        return hist

    def summary(self) -> dict:
        """What was injected, for reports and ``summary.json``."""
        return {
            "spec": self.config.describe(),
            "seed": self.config.seed,
            "cycles": self.cycle + 1,
            "frames_in": self.frames_in,
            "frames_out": self.frames_out,
            "injected": {k: v for k, v in self.injected.items() if v},
            "max_tx_per_cycle": max(self.tx_per_cycle, default=0),
        }

    def shutdown(self) -> None:
        """Shut the inner bus down (the wrapper itself holds nothing)."""
        self.inner.shutdown()


def bus_wrapper(faults: str | FaultConfig, **kwargs) -> Callable[[can.BusABC], FaultBus]:
    """A ``bus_wrapper`` for ``EmbeddedRun``; the wrapper built last is ``.last``."""

    def wrap(bus: can.BusABC) -> FaultBus:
        fb = FaultBus(bus, faults, **kwargs)
        wrap.last = fb  # type: ignore[attr-defined]
        return fb

    wrap.last = None  # type: ignore[attr-defined]
    return wrap
