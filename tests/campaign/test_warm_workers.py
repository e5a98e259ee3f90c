"""A campaign's workers load the kernels before its clock starts, and its summary gives that
time apart from the runs'.

Pass criteria:
  * ``warm_workers`` has every connected worker load the kernels of the parts asked for
    (the report's open-loop model: no campaign run calls it, so only the warm-up can have
    put it in a worker) and says how many did;
  * ``vecu campaign`` on that cluster says "N runs done in T s (kernels warm, loaded on 2
    workers in S s)" (the fixture compiled the two-track kernels before the cluster
    started; "(+ S s compiling the kernels on 2 workers)" if the sources changed since), and
    the text for kernels compiled here or on the workers names the seconds;
  * the parts a spec's runs need: its plant models, a fleet's decoder.
"""

from __future__ import annotations

import re

from tests.campaign.conftest import by_value, write_spec
from vecu.tools.campaign.engine import Warm, warm_workers
from vecu.tools.campaign.spec import Cell
from vecu.tools.cli import main
from vecu.tools.cli.commands.campaign import compile_note, kernel_parts


def _by_value():
    return by_value(__name__)


def _open_loop_signatures() -> int:
    """On a worker: the compiled signatures its open-loop kernel holds (loaded or compiled)."""
    from vecu.ecu.observer.uio import open_loop_step

    return len(open_loop_step.signatures)


def test_every_worker_loads_the_kernels_before_any_run(client):
    with _by_value():
        before = client.run(_open_loop_signatures)
        assert len(before) == 2 and set(before.values()) == {0}
        warm = warm_workers(client, ("report",))
        after = client.run(_open_loop_signatures)
    assert warm.workers == 2 and not warm.stopped
    assert set(after) == set(before) and min(after.values()) >= 1


def test_the_summary_states_the_kernels_apart(client, tmp_path, capsys):
    spec = write_spec(
        tmp_path / "s.toml",
        """
duration = 0.5
[sweep]
scenarios = ["step_steer"]
models = ["twotrack"]
modes = ["paper"]
seeds = [0, 1]
""",
    )
    argv = ["campaign", str(spec), "--scheduler", client.scheduler.address,
            "--out", str(tmp_path / "out"), "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    # warm: the fixture compiled the two-track kernels; compiled: the sources changed since
    note = (r"(kernels warm, loaded on 2 workers in \d+\.\d s"
            r"|\+ \d+ s compiling the kernels on 2 workers)")  # fmt: skip
    assert re.search(rf"2 runs done in \d+\.\d s \({note}\), 0 skipped", out), out


def test_compile_times_are_named():
    assert compile_note(0.0, Warm(workers=2, compiled=2, seconds=41.3)) == (
        "+ 41 s compiling the kernels on 2 workers"
    )
    assert compile_note(38.6, Warm(workers=2, compiled=0, seconds=1.94)) == (
        "+ 39 s compiling the kernels here, 1.9 s loading them on 2 workers"
    )
    assert compile_note(0.0, Warm(workers=1, compiled=0, seconds=0.84)) == (
        "kernels warm, loaded on 1 worker in 0.8 s"
    )
    assert "no worker" in compile_note(0.0, Warm())


def test_the_parts_a_spec_needs():
    assert kernel_parts([Cell(model="twotrack"), Cell(model="twotrack", seed=1)]) == ("twotrack",)
    assert kernel_parts([Cell(model="mb"), Cell(model="twotrack")]) == ("twotrack", "mb")
    assert kernel_parts([Cell(model="mb_cr")]) == ("twotrack",)
    assert kernel_parts([Cell(kind="replay", log="a.log", model="")]) == ("twotrack", "decoder")
