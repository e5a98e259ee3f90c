"""The FMU never crashes the process that hosts it, and refuses a bad step or input with an
FMI status and one sentence in its log (issue 23, part 3).

A host run is a fresh process (``tools.bench.fmu_soak.run_host``: started and waited for by the
test, killed past its timeout) that loads the FMU, co-simulates, frees it and exits, through
``fmpy.simulate_fmu``, a plain ``FMU2Slave`` and our cosim master, ``RUNS`` times each, two at
a time. Before the fix such processes died at exit (SIGABRT, ``corrupted double-linked
list``) in about half the runs: pythonfmu 0.7's FMI layer resets its interpreter guard after
the C++ runtime freed it (``tools.fmu.hostsafety``, fault 1); a bad value reference ended in
SIGSEGV at freeInstance (fault 2), and, while the references the layer releases were kept
in a list, at the process's exit under the debug allocator (the list released them once
more). Every failing call type also runs in a fresh process under that allocator
(``failing_calls.py``).
"""

from __future__ import annotations

import math
import os
import re
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2Fatal, fmi2OK

from vecu.tools.bench.fmu_soak import last_json, run_child, run_host
from vecu.tools.fmu.cosim import FmuInstance

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")

RUNS = 5  # fresh processes per host style
HOSTS = ("simulate_fmu", "slave", "cosim")
TIMEOUT_S = 120.0  # per process; a hang is a failure too
ROOT = Path(__file__).resolve().parents[2]  # the source tree the child imports, as this one
FAILING_CALLS = Path(__file__).with_name("failing_calls.py")  # the child's script
DEBUG_TIMEOUT_S = 600.0  # the child under the debug allocator; a hang is a failure too


@pytest.fixture(scope="module")
def host_runs(fmu_path: Path) -> dict[str, list[dict]]:
    jobs = [h for h in HOSTS for _ in range(RUNS)] + ["bad_reference"]
    with ThreadPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(lambda h: run_host(h, fmu_path, timeout=TIMEOUT_S), jobs))
    runs: dict[str, list[dict]] = {}
    for host, run in zip(jobs, done, strict=True):
        runs.setdefault(host, []).append(run)
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("host", HOSTS)
def test_host_process_exits_cleanly(host_runs: dict[str, list[dict]], host: str) -> None:
    runs = host_runs[host]
    assert len(runs) == RUNS
    for run in runs:
        assert run["exit"] == 0, run  # a signal is negative (-6 SIGABRT, -11 SIGSEGV)
        assert run["seen"], run  # the child did its co-simulation to the end


@pytest.mark.slow
def test_bad_value_reference_is_an_error_not_a_crash(host_runs: dict[str, list[dict]]) -> None:
    (run,) = host_runs["bad_reference"]
    assert run["exit"] == 0, run
    seen = run["seen"]
    assert [c["status"] for c in seen["calls"]] == [4, 4, 4], seen  # fmi2Fatal, from Python
    texts = [m.splitlines()[-1] for m in seen["messages"]]
    bad = seen["bad_reference"]
    assert texts[0].startswith(f"value reference {bad} is not a variable of this FMU"), texts
    assert "is IMU_ACCEL_YAW.AX, of type Real, not Integer" in texts[1], texts
    assert texts[2].endswith("an output; it cannot be set"), texts


def _initialized(fmu_path: Path) -> FmuInstance:
    fmu = FmuInstance(fmu_path, log=True)
    fmu.initialize()
    for name in fmu.names("input", False):
        fmu.set(name, 0)
    return fmu


def _status(call) -> int:
    with pytest.raises(FMICallException) as info:
        call()
    return info.value.status


def _new_messages(fmu: FmuInstance, seen: int) -> list[tuple[int, str]]:
    return fmu.messages[seen:]


def test_bad_step_size_is_discarded_and_the_instance_stays_usable(fmu_path: Path) -> None:
    with _initialized(fmu_path) as fmu:
        for h in (math.nan, math.inf, -math.inf, 0.0, -0.01):
            seen = len(fmu.messages)
            assert _status(lambda h=h: fmu.step(0.0, h)) == fmi2Discard, h
            (msg,) = _new_messages(fmu, seen)
            assert msg == (fmi2Discard, f"the communication step size is {h:g} s; give 0.01 s")
        seen = len(fmu.messages)
        fmu.step(0.0)  # refused steps changed nothing: the step at 0 is the first one
        fmu.step(0.01)
        assert not _new_messages(fmu, seen)
        assert not fmu.failed
        fmu.slave.getReal(fmu.vr(fmu.names("output", False, "Real")))
        assert _status(lambda: fmu.step(math.nan, 0.01)) == fmi2Discard
        assert fmu.messages[-1][1] == "the communication point is nan s; give a finite time"


def test_time_going_backwards_is_discarded(fmu_path: Path) -> None:
    with _initialized(fmu_path) as fmu:
        fmu.step(0.0)
        fmu.step(0.01)
        for t in (0.0, 0.015):
            seen = len(fmu.messages)
            assert _status(lambda t=t: fmu.step(t)) == fmi2Discard, t
            ((status, text),) = _new_messages(fmu, seen)
            assert status == fmi2Discard
            assert text.startswith(
                f"the communication point {t:g} s is before the end of the last step (0.02 s): "
                "time cannot go backwards"
            ), text
        fmu.step(0.02)  # on from the end of the last step
        assert not fmu.failed


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("WHEEL_SPEED_FRONT.WS_FL_QUALITY", 4, "give 0 .. 3"),
        ("STEERING_ANGLE.SAS_QUALITY", -1, "give 0 .. 3"),
        ("IMU_ACCEL_YAW.YAW_RATE", 7.0, "give -6.5534 .. 6.5534 rad/s (NaN: invalid)"),
        ("WHEEL_SPEED_REAR.WS_RL", -0.5, "give 0 .. 655.34 rad/s (NaN: invalid)"),
        ("IMU_ACCEL_YAW.AX", math.inf, "give -327.67 .. 327.67 m/s^2 (NaN: invalid)"),
    ],
)
def test_input_outside_its_dbc_range_is_refused(fmu_path: Path, name, value, expected) -> None:
    with FmuInstance(fmu_path, log=True) as fmu:
        assert _status(lambda: fmu.set(name, value)) >= fmi2Error
        errors = [text for status, text in fmu.messages if status >= fmi2Error]
        assert len(errors) == 1, fmu.messages
        sentence = errors[0].splitlines()[-1]
        assert sentence == f"input {name} = {value:g} is outside its DBC range; {expected}"
        assert not re.search(r"\w\. [A-Z]", sentence)


def test_nan_is_the_invalid_value_of_a_real_input(fmu_path: Path) -> None:
    with _initialized(fmu_path) as fmu:
        fmu.set("WHEEL_SPEED_FRONT.WS_FL", math.nan)  # sent as its invalid raw
        fmu.set("WHEEL_SPEED_FRONT.WS_FR", 655.344)  # within half an LSB of the range
        fmu.step(0.0)
        assert not fmu.failed and not fmu.messages


def test_exit_guard_takes_the_loaded_layer_only(fmu_path: Path, tmp_path: Path) -> None:
    """The guard of fault 1 holds the library an instance runs on, and never loads one."""
    from fmpy import extract

    from vecu.tools.fmu import hostsafety

    with FmuInstance(fmu_path) as fmu:
        so = Path(fmu._dir, "binaries", "linux64", "VecuEcu.so").resolve()
        assert str(so) in hostsafety._LIBS
    unloaded = Path(extract(str(fmu_path), str(tmp_path / "x")))
    before = dict(hostsafety._LIBS)
    hostsafety.guard_library_exit(str(unloaded / "resources"))
    hostsafety.guard_library_exit(None)
    assert before == hostsafety._LIBS


def _run_debug_host(fmu_path: Path) -> tuple[int | str, dict[str, Any] | None, str]:
    """``failing_calls.py`` in a fresh process under the debug allocator (freed memory
    filled, so a reference released too often cannot pass unseen) and faulthandler (a
    crash's traceback on stderr): its exit code (a signal negative, or "timeout"), its JSON
    and its stderr. The child is always waited for and killed if it outlives the call."""
    env = dict(os.environ, PYTHONMALLOC="debug")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, "-X", "faulthandler", str(FAILING_CALLS), str(fmu_path)]
    code, out, err = run_child(cmd, DEBUG_TIMEOUT_S, env)
    return code, last_json(out), err


@pytest.mark.slow
def test_failing_calls_never_crash_the_host_under_the_debug_allocator(fmu_path: Path) -> None:
    """Every failing call type, each on an instance of its own, then freeInstance and the
    process's exit: exit 0, each call refused with its status and sentence, and every
    instance freed (the layer's references given back exactly: none released twice, none
    kept for ever)."""
    code, seen, err = _run_debug_host(fmu_path)
    tail = err.splitlines()[-30:]
    assert code == 0, (code, tail)  # -11: SIGSEGV (a use after free), -6: SIGABRT
    assert seen is not None, tail
    calls = {name: [(c["status"], c["text"]) for c in run["calls"]] for name, run in seen.items()}
    ((s1, t1), (s2, t2), (s3, t3)) = calls["bad_references"]
    assert (s1, s2, s3) == (fmi2Fatal,) * 3, calls  # an exception, from Python
    assert re.fullmatch(r"value reference \d+ is not a variable of this FMU .*", t1), t1
    assert "is IMU_ACCEL_YAW.AX, of type Real, not Integer" in t2, t2
    assert t3.endswith("an output; it cannot be set"), t3
    ((status, text),) = calls["out_of_range"]
    assert status == fmi2Fatal, calls
    assert text.startswith("input IMU_ACCEL_YAW.YAW_RATE = 7 is outside its DBC range"), text
    ((status, text),) = calls["bad_step"]
    assert status == fmi2Fatal, calls
    assert text.startswith("the communication step is 20 ms but the ECU runs a 10 ms"), text
    ((status, text),) = calls["bad_parameter"]
    assert (status, text) == (fmi2Fatal, "parameter theta is 0.5 1/s; give 1 .. 1000 1/s"), calls
    # the control: a refused step raises nothing, and the instance steps on
    assert calls["discarded_step"] == [
        (fmi2Discard, "the communication step size is nan s; give 0.01 s"),
        (fmi2OK, ""),
    ], calls
    assert {name: run["freed"] for name, run in seen.items()} == dict.fromkeys(seen, True)
    assert "not properly shut down" not in err, tail  # a failed instance's bus, at its free
