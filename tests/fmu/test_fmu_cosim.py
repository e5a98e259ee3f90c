"""The FMU co-simulated with FMPy against our plant equals ``vecu run`` (EmbeddedRun) on
the same scenario and seed: every estimate within half an LSB, the same validity, and the
ECU's frames bit for bit, on both port sets."""

from __future__ import annotations

import collections
import math
from pathlib import Path

import numpy as np
import pytest

from vecu.ecu.com.layout import F_SCALE, S_HAS_INVALID, S_INVALID
from vecu.tools.cli.modes import resolve_mode
from vecu.tools.fmu.cosim import FmuInstance, cosimulate
from vecu.tools.fmu.ports import VALID_SUFFIX, output_codec
from vecu.tools.rig.embedded import ESTIMATES, EmbeddedRun

SCENARIO, SEED, DURATION = "paper_braking_in_turn", 3, 2.0


def embedded(model: str):
    """``vecu run``'s runner: its estimates per cycle and the frames its ECU sent."""
    run = EmbeddedRun(
        SCENARIO,
        model=model,
        seed=SEED,
        duration=DURATION,
        mode=resolve_mode("auto", "cr_vehicle2"),
    )
    frames = collections.defaultdict(list)
    run.ecu.frame_listeners.append(lambda m: frames[m.arbitration_id].append(list(m.data)))
    run.run()
    n = run.cycles_done
    est = {k: run.recorder.est[:n, j] for j, k in enumerate(ESTIMATES)}
    return est, {fid: np.array(v) for fid, v in frames.items()}, n


@pytest.mark.parametrize(("model", "port_set"), [("twotrack", "signal"), ("mb", "bus")])
def test_fmu_equals_vecu_run(fmu_path: Path, model: str, port_set: str) -> None:
    with FmuInstance(fmu_path) as fmu:
        got = cosimulate(fmu, SCENARIO, model=model, seed=SEED, duration=DURATION,
                         port_set=port_set)  # fmt: skip
    est, frames, n = embedded(model)
    assert got.cycles == n
    oc = output_codec()
    for key, (msg, sig) in ESTIMATES.items():
        k = oc.signal_slot(msg, sig)
        half_lsb = 0.5 * oc.layout.sig_f[k, F_SCALE]
        a, b = got.real[f"{msg}.{sig}"], est[key]
        assert np.array_equal(np.isnan(a), np.isnan(b)), key
        assert np.array_equal(got.valid[f"{msg}.{sig}{VALID_SUFFIX}"], ~np.isnan(b)), key
        ok = ~np.isnan(b)
        assert ok.sum() > n // 2, key  # the estimates were valid most of the run
        err = np.abs(a[ok] - b[ok])
        assert err.max() <= half_lsb * (1 + 1e-9), (key, err.max(), half_lsb)
    # every output message, every cycle, bit for bit; frame counters count them
    for mi, name in enumerate(oc.message_names):
        sent = frames[int(oc.frame_id[mi])]
        assert sent.shape == (n, int(oc.length[mi])), name
        assert np.array_equal(got.frames[name], sent), name
        assert np.array_equal(got.counts[name], np.arange(1, n + 1)), name


def test_signal_outputs_are_the_decoded_frames(fmu_path: Path) -> None:
    """Each signal output is its frame decoded (cantools as the oracle), invalid raws as
    NaN or the Integer's raw with _VALID false."""
    with FmuInstance(fmu_path) as fmu:
        got = cosimulate(fmu, SCENARIO, model="twotrack", seed=SEED, duration=0.3)
    oc = output_codec()
    db = oc.db
    seen_invalid = 0
    for mi, name in enumerate(oc.message_names):
        m = db.get_message_by_name(name)
        for k in (5, got.cycles - 1):
            data = bytes(int(x) for x in got.frames[name][k])
            raw = m.decode(data, decode_choices=False, scaling=False)
            phys = m.decode(data, decode_choices=False)
            for j in oc.message_slots(mi):
                sig = oc.layout.signal_names[j][1]
                if sig in ("CRC", "COUNTER"):
                    continue
                full = f"{name}.{sig}"
                invalid = bool(oc.layout.sig_i[j, S_HAS_INVALID]) and raw[sig] == int(
                    oc.layout.sig_i[j, S_INVALID]
                )
                seen_invalid += invalid
                value = got.real[full][k] if full in got.real else got.integer[full][k]
                if invalid:
                    assert not got.valid[full + VALID_SUFFIX][k]
                    assert math.isnan(value) or value == raw[sig], full
                else:
                    assert math.isclose(value, phys[sig], abs_tol=1e-9), (full, value)
                    if full + VALID_SUFFIX in got.valid:
                        assert got.valid[full + VALID_SUFFIX][k]
    assert seen_invalid > 0  # at cycle 5 the ECU still sends some estimates invalid
