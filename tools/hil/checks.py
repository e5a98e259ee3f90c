"""The contract checks of ``vecu hil-check`` over one ``Recording`` (``tools.hil.rig``).

Each check has a name ``GROUP`` or ``GROUP.ITEM`` and passes or fails with one line saying
what was measured against which limit (``Tolerances``, ``tools.hil.tolerances``):

    ecu_present              an ECU_STATUS frame was seen before the session
    bench_realtime           the bench kept its own 10 ms schedule (else nothing is judged
                             fairly: give it a real-time priority or a quieter machine)
    cycle_time.MSG           median interval = DBC cycle time, jitter p99, longest gap
    e2e_crc.MSG              CRC-8 of every frame (Profile 11 style, the DBC's Data ID)
    e2e_counter.MSG          counter sequence 0..14: no repeats or jumps, few lost frames
    response_latency         IMU fault probes: the slowest response (phase wait + processing)
    processing_latency       the fastest response over the phase sweep (~ processing time)
    timeout_reaction.MSG     wheel speeds stopped: estimates invalid within detect_ms
    timeout_independent.MSG  estimates that do not depend on them (FZ: IMU only) stay valid
    recovery.MSG             wheel speeds back: estimates valid again within recover_ms
    values.NAME              estimate - truth (max |e|, RMS) in the scored windows

Frames are read by the contract alone (``tools.hil.contract``: cantools and the plant's
CRC), never by our ECU's codec. Times come from ``time.monotonic_ns`` on the bench. An
estimate arriving at t is the ECU's answer to the last input period sent before t, which
integrates 10 ms ahead: it is compared with the truth one period later (as
``tools.rig.embedded.ALIGN_CYCLES``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from vecu.plant import truth as T
from vecu.plant.contract import e2e
from vecu.tools.hil.contract import OutputContract
from vecu.tools.hil.rig import PERIOD_NS, STATUS_MESSAGE, Recording
from vecu.tools.hil.tolerances import Tolerances

WHEELS = T.WHEELS
# quantity -> [(message, signal, truth name)]
QUANTITIES: dict[str, list[tuple[str, str, str]]] = {
    "vx": [("EST_VEHICLE_SPEED", "VX", "vx")],
    "vy": [("EST_VEHICLE_SPEED", "VY", "vy")],
    "yaw_rate": [("EST_VEHICLE_SPEED", "YAW_RATE", "yaw_rate")],
    "sideslip": [("EST_VEHICLE_ANGLES", "SIDESLIP", "sideslip")],
    "torque": [("EST_WHEEL_TORQUE", f"T_{w}", f"torque_{w}") for w in WHEELS],
    "fx": [("EST_TIRE_FX", f"FX_{w}", f"fx_{w}") for w in WHEELS],
    "fy": [("EST_TIRE_FY", f"FY_{w}", f"fy_{w}") for w in WHEELS],
    "fz": [("EST_TIRE_FZ", f"FZ_{w}", f"fz_{w}") for w in WHEELS],
}
DEPENDENT = ("EST_WHEEL_TORQUE", "EST_TIRE_FX", "EST_TIRE_FY", "EST_VEHICLE_SPEED")
INDEPENDENT = ("EST_TIRE_FZ",)
BENCH_LATE_FRACTION = 0.05  # the bench's own periods may be > 1 ms late this often
PROBE_WINDOW_NS = 3 * PERIOD_NS  # a probe answered later than this counts as unanswered
MAX_COUNTER_STEP = 3  # a counter step up to this is frames lost (1-2), beyond it a jump
# after the wheel speeds came back, a stall of either side this long (the bench's input sends,
# or the ECU's frames of the message judged) is a new outage for the ECU, whose input timeout
# it may reach (40 ms): what it sends invalid after one is its reaction, not a failed recovery
# (the cycle-time and bench_realtime checks judge the stall itself). Seen in the in-process
# rig with three CPU-bound processes on a 2-core box: "invalid again in 4 frames".
STALL_NS = 3 * PERIOD_NS


@dataclass
class CheckResult:
    name: str
    passed: bool
    reason: str  # one line: the measurement and its limit (why it failed, if it did)
    measured: dict = field(default_factory=dict)

    @property
    def group(self) -> str:
        return self.name.split(".", 1)[0]

    def as_dict(self) -> dict:
        return asdict(self)


def _ms(ns: float) -> float:
    return float(ns) / 1e6


class Decoded:
    """Every recorded frame of each output message, decoded (NaN: invalid or unreadable)."""

    def __init__(self, rec: Recording, contract: OutputContract) -> None:
        self.contract = contract
        self.t: dict[str, np.ndarray] = {}
        self.raw: dict[str, list[bytes]] = {}
        self.vals: dict[str, np.ndarray] = {}
        self.sig: dict[str, list[str]] = {}
        for mi, name in enumerate(contract.message_names):
            t, data = rec.frames(int(contract.frame_id[mi]))
            sigs = contract.signals[mi]
            vals = np.full((len(data), len(sigs)), np.nan)
            for j, d in enumerate(data):
                row = contract.decode(mi, d)
                if row is not None:
                    vals[j] = row
            self.t[name], self.raw[name], self.vals[name] = t, data, vals
            self.sig[name] = list(sigs)

    def column(self, msg: str, sig: str) -> np.ndarray:
        return self.vals[msg][:, self.sig[msg].index(sig)]

    def data_columns(self, msg: str) -> np.ndarray:
        """The estimate signals of a message (not CRC, COUNTER, YAW_TURNS)."""
        keep = [i for i, s in enumerate(self.sig[msg]) if s not in ("CRC", "COUNTER")]
        return self.vals[msg][:, keep]


def check_cycle_time(dec: Decoded, tol: Tolerances) -> list[CheckResult]:
    ct = tol.cycle_time
    out = []
    for mi, name in enumerate(dec.contract.message_names):
        period = int(dec.contract.cycle_ns[mi]) / 1e6 or ct["period_ms"]
        t = dec.t[name]
        n = f"cycle_time.{name}"
        if t.size < 3:
            out.append(CheckResult(n, False, f"only {t.size} frames received"))
            continue
        iv = np.diff(t) / 1e6
        med = float(np.median(iv))
        jit = float(np.percentile(np.abs(iv - period), 99))
        gap = float(iv.max())
        m = {"frames": int(t.size), "median_ms": med, "jitter_p99_ms": jit, "max_ms": gap}
        if abs(med - period) > ct["period_tol_ms"]:
            why = f"median interval {med:.2f} ms, expected {period:.1f} +- {ct['period_tol_ms']}"
        elif jit > ct["jitter_p99_ms"]:
            why = f"jitter p99 {jit:.2f} ms > {ct['jitter_p99_ms']} ms"
        elif gap > ct["max_gap_ms"]:
            why = f"longest interval {gap:.1f} ms > {ct['max_gap_ms']} ms (frames missing)"
        else:
            out.append(CheckResult(n, True, f"median {med:.2f} ms, jitter p99 {jit:.2f} ms", m))
            continue
        out.append(CheckResult(n, False, why, m))
    return out


def check_e2e(dec: Decoded, tol: Tolerances) -> list[CheckResult]:
    lim = tol.e2e
    out = []
    for mi, name in enumerate(dec.contract.message_names):
        data_id = dec.contract.data_id[mi]
        if data_id is None:
            why = "the DBC gives this message no E2E header (CRC and COUNTER signals)"
            out.append(CheckResult(f"e2e_crc.{name}", False, why))
            continue
        crc_err = seq_err = lost = 0
        first_bad = None
        last = -1
        unreadable = 0  # CRC failures since the last good frame: received, not lost
        for j, d in enumerate(dec.raw[name]):
            if not e2e.crc_holds(data_id, d):
                crc_err += 1
                unreadable += 1
                first_bad = j if first_bad is None else first_bad
                continue
            ctr = d[1] & e2e.COUNTER_MASK
            step = (ctr - last) % e2e.COUNTER_MODULO if last >= 0 else 1
            if step == 0 or step > MAX_COUNTER_STEP:  # repeated or jumping
                seq_err += 1
            elif step > 1:  # frames lost between the nodes
                lost += max(step - 1 - unreadable, 0)
            last, unreadable = ctr, 0
        n = len(dec.raw[name])
        m = {"frames": n, "crc_errors": crc_err, "sequence_errors": seq_err, "lost": lost}
        ok = crc_err <= lim["max_crc_errors"] and n > 0
        why = (
            f"{crc_err} of {n} frames fail the CRC (first at frame {first_bad})"
            if crc_err
            else ("no frames" if n == 0 else f"{n} frames, CRC ok")
        )
        out.append(CheckResult(f"e2e_crc.{name}", ok, why, m))
        ok = seq_err <= lim["max_sequence_errors"] and lost <= lim["max_lost_frames"] and n > 0
        why = (
            f"{seq_err} repeated/jumping counters, {lost} frames lost "
            f"(limits {lim['max_sequence_errors']:.0f}, {lim['max_lost_frames']:.0f})"
        )
        out.append(CheckResult(f"e2e_counter.{name}", ok, why, m))
    return out


def check_latency(rec: Recording, dec: Decoded, tol: Tolerances) -> list[CheckResult]:
    lim = tol.latency
    t = dec.t[STATUS_MESSAGE]
    imu_ok = dec.column(STATUS_MESSAGE, "INPUT_VALID_IMU")
    resp = []
    for p in rec.probe_ns:
        j = int(np.searchsorted(t, p, side="right"))
        while j < t.size and t[j] - p <= PROBE_WINDOW_NS:
            if imu_ok[j] == 0.0:
                resp.append(_ms(t[j] - p))
                break
            j += 1
    n_sent = len(rec.probe_ns)
    m = {"probes": n_sent, "answered": len(resp), "responses_ms": resp}
    if len(resp) < max(lim["min_answered"], 1):
        why = (
            f"{len(resp)} of {n_sent} IMU fault probes answered (ECU_STATUS.INPUT_VALID_IMU "
            f"= 0 within {_ms(PROBE_WINDOW_NS):.0f} ms), need {lim['min_answered']:.0f}"
        )
        return [
            CheckResult("response_latency", False, why, m),
            CheckResult("processing_latency", False, why, m),
        ]
    worst, best = max(resp), min(resp)
    m.update(max_ms=worst, min_ms=best, median_ms=float(np.median(resp)))
    ok = worst <= lim["response_max_ms"]
    why = f"slowest response {worst:.2f} ms (limit {lim['response_max_ms']} ms)"
    res = [CheckResult("response_latency", ok, why, m)]
    ok = best <= lim["processing_max_ms"]
    why = (
        f"fastest response over the phase sweep {best:.2f} ms (limit {lim['processing_max_ms']} ms)"
    )
    res.append(CheckResult("processing_latency", ok, why, m))
    return res


def _all_invalid(dec: Decoded, msg: str) -> np.ndarray:
    return np.all(~np.isfinite(dec.data_columns(msg)), axis=1)


def _all_valid(dec: Decoded, msg: str) -> np.ndarray:
    return np.all(np.isfinite(dec.data_columns(msg)), axis=1)


def _first_stall(sends: np.ndarray, t: np.ndarray, since: int, until: int) -> int | None:
    """Where the first gap of STALL_NS or more in (since, until) [ns] began, between the bench's
    input sends ``sends`` [ns] or between the frames ``t`` [ns]; None if neither side stalled
    there (``STALL_NS``)."""
    starts = []
    for times in (sends, t):
        gap = np.flatnonzero((np.diff(times) >= STALL_NS) & (times[:-1] > since))
        if gap.size and times[gap[0]] < until:
            starts.append(int(times[gap[0]]))
    return min(starts) if starts else None


def check_timeout(rec: Recording, dec: Decoded, tol: Tolerances) -> list[CheckResult]:
    lim = tol.timeout
    last, first = rec.ws_last_before_gap_ns, rec.ws_first_after_gap_ns
    if last < 0 or first < 0:
        why = "the session ended before the wheel-speed gap was played (use a longer --duration)"
        return [CheckResult("timeout_reaction", False, why)]
    out = []
    detect_ns = lim["detect_ms"] * 1e6
    recover_ns = lim["recover_ms"] * 1e6
    probe0 = rec.probe_ns[0] if rec.probe_ns else rec.end_ns
    sends = np.unique(rec.last_input_ns[rec.last_input_ns >= 0])  # the bench's input sends
    for msg in DEPENDENT:
        t = dec.t[msg]
        bad = _all_invalid(dec, msg)
        during = (t > last + detect_ns) & (t < first)
        m = {"gap_ms": _ms(first - last), "frames_in_gap": int(during.sum())}
        inval = np.flatnonzero((t > last) & (t < first) & bad)
        if inval.size:
            m["detect_ms"] = _ms(t[inval[0]] - last)
        if not during.any():
            out.append(CheckResult(f"timeout_reaction.{msg}", False, "no frames in the gap", m))
        elif not bad[during].all():
            k = np.flatnonzero(during & ~bad)[-1]
            why = (
                f"still valid {_ms(t[k] - last):.0f} ms after the last wheel-speed frame "
                f"(limit {lim['detect_ms']:.0f} ms)"
            )
            out.append(CheckResult(f"timeout_reaction.{msg}", False, why, m))
        else:
            why = f"invalid after {m.get('detect_ms', float('nan')):.0f} ms"
            out.append(CheckResult(f"timeout_reaction.{msg}", True, why, m))
        after = (t >= first) & (t < probe0)
        good = np.flatnonzero(after & _all_valid(dec, msg))
        rm = {"recover_ms": _ms(t[good[0]] - first) if good.size else None}
        if not good.size:
            why = "never valid again after the wheel speeds came back"
            out.append(CheckResult(f"recovery.{msg}", False, why, rm))
            continue
        judged = after & (t > t[good[0]])
        stall = _first_stall(sends, t, t[good[0]], probe0)
        if stall is not None:
            judged &= t <= stall
        bad_after = np.flatnonzero(judged & ~_all_valid(dec, msg))
        ok = t[good[0]] - first <= recover_ns and bad_after.size == 0
        why = f"valid again {rm['recover_ms']:.0f} ms after the first new wheel-speed frame"
        why += f" (limit {lim['recover_ms']:.0f} ms)"
        if bad_after.size:
            why += f"; invalid again in {bad_after.size} frames after that"
        if stall is not None:
            why += f"; not judged after a stall at +{_ms(stall - first):.0f} ms"
            rm["stall_ms"] = _ms(stall - first)
        out.append(CheckResult(f"recovery.{msg}", ok, why, rm))
    for msg in INDEPENDENT:
        t = dec.t[msg]
        during = (t > last) & (t < first)
        n_bad = int((~_all_valid(dec, msg))[during].sum())
        why = f"{n_bad} of {int(during.sum())} frames invalid while only the wheel speeds failed"
        ok = n_bad == 0 and during.any()
        out.append(CheckResult(f"timeout_independent.{msg}", ok, why, {"invalid": n_bad}))
    return out


def _score_windows(rec: Recording, tol: Tolerances) -> list[tuple[float, float]]:
    """Windows of simulated time [s] where values are scored."""
    tl, v = rec.timeline, tol.values
    dt = PERIOD_NS / 1e9
    end = tl.periods * dt
    wins = [(v["settle_s"], tl.gap_start * dt)]
    back = (tl.probe_periods[-1] + 1) * dt if tl.probe_periods else tl.gap_end * dt
    wins.append((back + v["resettle_s"], end))
    return [(a, b) for a, b in wins if b - a >= 0.2]


def check_values(rec: Recording, dec: Decoded, tol: Tolerances) -> list[CheckResult]:
    inputs = rec.last_input_ns
    wins = _score_windows(rec, tol)
    out = []
    for q, rows in QUANTITIES.items():
        lim = tol.quantities.get(q)
        if lim is None:
            continue
        errs, n_frames, n_valid = [], 0, 0
        for msg, sig, tname in rows:
            t = dec.t[msg]
            est = dec.column(msg, sig)
            k = np.searchsorted(inputs, t, side="right") - 1  # input period answered
            k1 = k + 1  # the estimate is for one period later
            ok = (k >= 0) & (k1 < rec.truth.shape[0])
            ts = np.where(ok, k1, 0) * PERIOD_NS / 1e9
            inwin = np.zeros(t.size, dtype=bool)
            for a, b in wins:
                inwin |= (ts >= a) & (ts < b)
            col = T.NAMES.index(tname)
            known = np.zeros(t.size, dtype=bool)  # truth exists (the period was played)
            known[ok] = np.isfinite(rec.truth[k1[ok], col])
            inwin &= ok & known
            n_frames += int(inwin.sum())
            fin = inwin & np.isfinite(est)
            n_valid += int(fin.sum())
            errs.append(est[fin] - rec.truth[k1[fin], col])
        e = np.concatenate(errs) if errs else np.zeros(0)
        name = f"values.{q}"
        frac = n_valid / n_frames if n_frames else 0.0
        m = {"windows_s": wins, "frames": n_frames, "valid_fraction": frac}
        if n_frames == 0:
            out.append(CheckResult(name, False, "no frames in the scored windows", m))
            continue
        if frac < tol.values["min_valid_fraction"]:
            why = f"only {100 * frac:.0f} % of the frames in the scored windows valid"
            out.append(CheckResult(name, False, why, m))
            continue
        mx, rms = float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e)))
        m.update(max_abs=mx, rms=rms)
        ok = mx <= lim["max_abs"] and rms <= lim["rms"]
        why = (
            f"max |e| {mx:.4g} (limit {lim['max_abs']:.4g}), RMS {rms:.4g} (limit {lim['rms']:.4g})"
        )
        out.append(CheckResult(name, ok, why, m))
    return out


def run_checks(rec: Recording, contract: OutputContract, tol: Tolerances) -> list[CheckResult]:
    """Every check of the contract (the ECU's DBC: ``HilRig.outputs``), in report order."""
    if not rec.ecu_seen:
        why = "no ECU_STATUS frame seen on the bus: is the ECU running on this bus?"
        return [CheckResult("ecu_present", False, why)]
    dec = Decoded(rec, contract)
    res = [CheckResult("ecu_present", True, "ECU_STATUS seen")]
    n = max(rec.timeline.periods, 1)
    late = rec.late_periods / n
    m = {"late_periods": rec.late_periods, "skipped_periods": rec.skipped_periods}
    ok = rec.skipped_periods == 0 and late <= BENCH_LATE_FRACTION
    why = (
        f"the bench itself: {rec.late_periods} of {n} periods more than 1 ms late, "
        f"{rec.skipped_periods} skipped (limits {100 * BENCH_LATE_FRACTION:.0f} %, 0)"
    )
    res.append(CheckResult("bench_realtime", ok, why, m))
    res += check_cycle_time(dec, tol)
    res += check_e2e(dec, tol)
    res += check_latency(rec, dec, tol)
    res += check_timeout(rec, dec, tol)
    res += check_values(rec, dec, tol)
    return res
