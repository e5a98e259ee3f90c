"""Every real-time entry point applies the process set-up of ``tools.rig.rtsetup``; lockstep never.

The set-up itself: the heap is frozen (``gc.get_freeze_count() > 0``) while the loop runs
and unfrozen after it; SCHED_FIFO and the CPU affinity are applied or refused gracefully
and restored. Each entry point is run for a few cycles on the virtual bus with a spy that
wraps the real functions and records the freeze count the loop starts with.
"""

from __future__ import annotations

import gc
import json
import os
import uuid

import can
import pytest

from vecu.tools.cli import main
from vecu.tools.hil.rig import HilRig
from vecu.tools.rig import rtsetup
from vecu.tools.rig.embedded import EmbeddedRun


@pytest.fixture
def rt_calls(monkeypatch):
    """Calls of prepare / release (with the freeze count after each), real ones underneath."""
    calls: list[tuple] = []
    real_prepare, real_release = rtsetup.prepare_realtime, rtsetup.release_realtime

    def prepare(priority=None, cpu=None):
        done = real_prepare(priority, cpu)
        calls.append(("prepare", priority, cpu, gc.get_freeze_count()))
        return done

    def release():
        real_release()
        calls.append(("release", gc.get_freeze_count()))

    monkeypatch.setattr(rtsetup, "prepare_realtime", prepare)
    monkeypatch.setattr(rtsetup, "release_realtime", release)
    return calls


def _applied_once(calls) -> None:
    assert [c[0] for c in calls] == ["prepare", "release"], calls
    assert calls[0][3] > 1000  # the heap (a few 1e5 objects) frozen while the loop ran
    assert calls[1][1] == 0  # and unfrozen after it


@pytest.fixture
def channel():
    return f"vecu-rt-{uuid.uuid4().hex[:8]}"


def test_realtime_freezes_the_heap_and_restores_everything():
    assert gc.get_freeze_count() == 0
    before = (os.sched_getscheduler(0), os.sched_getaffinity(0))
    cpu = min(before[1])
    with rtsetup.realtime(priority=1, cpu=cpu) as done:
        assert gc.get_freeze_count() > 1000
        assert done["gc"].startswith("frozen ")
        assert done["affinity"] == f"cpu {cpu}" and os.sched_getaffinity(0) == {cpu}
        # granted where the process may (CAP_SYS_NICE, LimitRTPRIO), refused otherwise
        assert done["scheduler"] == "SCHED_FIFO 1" or done["scheduler"].startswith("refused")
        if done["scheduler"] == "SCHED_FIFO 1":
            assert os.sched_getscheduler(0) == os.SCHED_FIFO
    assert gc.get_freeze_count() == 0
    assert (os.sched_getscheduler(0), os.sched_getaffinity(0)) == before


def test_a_refused_step_is_reported_not_raised():
    with rtsetup.realtime(cpu=100_000) as done:  # no such CPU
        assert done["affinity"].startswith("refused")
        assert rtsetup.refusals(done) == [f"real-time set-up: affinity {done['affinity']}; "
                                          "running without it"]  # fmt: skip
    assert gc.get_freeze_count() == 0


def test_vecu_ecu_runs_its_loop_with_the_setup(rt_calls, channel, tmp_path):
    out = tmp_path / "summary.json"
    argv = ["ecu", "--interface", "virtual", "--channel", channel, "--duration", "0.05"]
    assert main([*argv, "--summary-json", str(out)]) == 0
    _applied_once(rt_calls)
    setup = json.loads(out.read_text())["realtime"]["setup"]
    assert int(setup["gc"].split()[1]) > 1000, setup


def test_vecu_plant_realtime_runs_with_the_setup_and_lockstep_without(rt_calls, channel):
    argv = ["plant", "--interface", "virtual", "--channel", channel, "--model", "twotrack",
            "--sensors", "ideal", "--no-truth", "--duration", "0.05"]  # fmt: skip
    assert main([*argv, "--lockstep"]) == 0
    assert rt_calls == []
    assert main(argv) == 0
    _applied_once(rt_calls)


def test_vecu_run_realtime_runs_with_the_setup_and_lockstep_without(rt_calls):
    res = EmbeddedRun(model="twotrack", sensors="ideal", duration=0.05).run()
    assert rt_calls == [] and res.realtime == {}
    res = EmbeddedRun(model="twotrack", sensors="ideal", duration=0.05).run(realtime=True)
    _applied_once(rt_calls)
    assert res.realtime["setup"]["gc"].startswith("frozen ")


def test_hil_rig_plays_its_session_with_the_setup(rt_calls, channel):
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        HilRig(bus, model="twotrack", sensors="ideal", duration_s=0.05).run()
    finally:
        bus.shutdown()
    _applied_once(rt_calls)


def test_the_benchmarks_realtime_child_runs_with_the_setup():
    from vecu.tools.bench import ecu_bench

    res = ecu_bench.realtime_1ms(ticks=50)  # a child process of its own
    assert int(res["setup"]["gc"].split()[1]) > 1000, res["setup"]
