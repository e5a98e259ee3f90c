"""Floods: 1e5 frames of unknown IDs, a babbling input ID, spoofed own IDs (SPEC 6).

Runs the two-track plant and the ECU in lockstep (``EmbeddedRun``, 5 s of
sine-with-dwell, 501 cycles) once clean and once through the fault bus.

Pass criteria:
  * 200 frames of an unknown ID per cycle (100 200 frames): estimates bit-identical to
    the clean run, every flood frame counted as unknown, every cycle run and sending its
    7 frames, no stage overflow, traced memory growth over the flood < 1 MB;
  * a babbling input (200 copies of the wheel-speed front frame per cycle, 100 200
    frames): estimates bit-identical, G_MAX_RX_PER_CYCLE frames per cycle decoded, the
    rest counted as babbling and ignored unchecked; memory growth < 1 MB;
  * a babbling input with garbage (random bytes, shuffled among the real frames): the
    input is judged invalid (never an unflagged value: every estimate sent while valid
    is finite and the input's valid flag is 0 whenever it is babbling garbage);
  * a flood beyond the stage capacity (1000 frames per cycle) is counted as stage
    overflow and survived: every cycle runs and sends 7 frames, nothing non-finite.
"""

from __future__ import annotations

import gc
import tracemalloc

import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.rig.embedded import EmbeddedRun

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

SCENARIO = dict(scenario="sine_with_dwell", model="twotrack", seed=0, truth=False)
WARM = 50  # cycles before the memory baseline


def _run(spec: str | None, trace: bool = False):
    wrap = bus_wrapper(spec) if spec else None
    run = EmbeddedRun(**SCENARIO, bus_wrapper=wrap)
    run.ecu.publish_timing = False
    growth = None
    try:
        for k in range(run._n):
            if trace and k == WARM:
                gc.collect()
                tracemalloc.start()
                base = tracemalloc.get_traced_memory()[0]
            run.cycle(k, k * ECU_CYCLE_NS)
        if trace:
            gc.collect()
            growth = tracemalloc.get_traced_memory()[0] - base
            tracemalloc.stop()
    finally:
        run.close()
    est = run.recorder.est[: run.cycles_done].copy()
    return run, est, (wrap.last if wrap else None), growth


@pytest.fixture(scope="module")
def clean():
    run, est, _, _ = _run(None)
    return run, est


def _same(a, b) -> bool:
    return np.array_equal(a, b, equal_nan=True)


def test_flood_of_unknown_ids_changes_no_estimate(clean):
    _, ref_est = clean
    run, est, fb, growth = _run("seed=1; flood:id=0x123,count=200", trace=True)
    c = run.ecu.counters()
    assert fb.injected["flood"] == 200 * run.cycles_done >= 100_000
    assert _same(est, ref_est)
    assert c["unknown_id"] == fb.injected["flood"]
    assert c["cycles"] == run.cycles_done and c["stage_overflow"] == 0
    assert fb.tx_per_cycle == {N_OUT: run.cycles_done}
    assert growth < 1_000_000, growth


def test_babbling_input_copies_are_ignored_and_change_no_estimate(clean):
    _, ref_est = clean
    spec = "seed=2; flood:id=0xA0,count=200,data=replay"
    run, est, fb, growth = _run(spec, trace=True)
    c = run.ecu.counters()
    n = run.cycles_done
    allowed = int(run.ecu.cfg[s.G_MAX_RX_PER_CYCLE])
    assert fb.injected["flood"] == 200 * n >= 100_000
    assert _same(est, ref_est)
    assert c["babbling_WHEEL_SPEED_FRONT"] == fb.injected["flood"] - (allowed - 1) * n
    assert c["babbling_cycles"] == n
    assert c["e2e"]["WHEEL_SPEED_FRONT"][7] == (allowed - 1) * n  # the decoded copy: REPEATED
    assert c["stage_overflow"] == 0 and fb.tx_per_cycle == {N_OUT: n}
    assert growth < 1_000_000, growth


def test_babbling_garbage_invalidates_the_input_never_a_wrong_value(clean):
    run, est, _, _ = _run("seed=3; flood:id=0xA0,count=50,data=random,where=mixed,start=1,stop=4")
    c = run.ecu.counters()
    valid = run.recorder.valid[: run.cycles_done]
    t = np.arange(run.cycles_done) * 0.01
    during = (t >= 1.2) & (t < 4.0)
    assert c["babbling_cycles"] == 300
    assert valid[during].mean() < 0.2  # judged invalid (E2E errors of the decoded garbage)
    assert np.isfinite(est[valid == 1]).all()
    assert np.isnan(est[(valid == 0) & during][:, :4]).all()  # torques sent as invalid
    assert valid[t > 4.5].all()  # recovered once the babbling stopped


def test_flood_beyond_the_stage_capacity_is_counted_and_survived():
    run, est, _, _ = _run("seed=4; flood:id=0x7FF,count=1000,where=mixed,start=1,stop=2")
    c = run.ecu.counters()
    assert c["stage_overflow"] > 0
    assert c["cycles"] == run.cycles_done
    assert c["tx_frames"] == N_OUT * run.cycles_done  # (the bus's per-drain count is cut short)
    valid = run.recorder.valid[: run.cycles_done]
    assert np.isfinite(est[valid == 1]).all()
    assert valid[-100:].all()


def test_spoofed_own_ids_are_flagged_and_change_no_estimate(clean):
    _, ref_est = clean
    run, est, fb, _ = _run("seed=5; spoof=0.2:count=2")
    c = run.ecu.counters()
    assert fb.injected["spoof"] > 100
    assert c["foreign_tx"] == fb.injected["spoof"]
    assert _same(est, ref_est)
