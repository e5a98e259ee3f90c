"""A campaign spec is counted before it is expanded: more than ``MAX_RUNS`` runs is one
sentence with the count, fast and small in memory (a spec of 10^6 runs took 11.5 GB and
699 s before any run); a results store without rows writes no file (issue 23)."""

from __future__ import annotations

import time
import tracemalloc

import pytest

from vecu.common.errors import ConfigError
from vecu.tools.campaign import spec as campaign_spec
from vecu.tools.campaign.spec import MAX_RUNS, load_spec, sweep_size

MILLION = """
name = "million"
duration = 1.0
[sweep]
scenarios = ["paper_braking_in_turn", "step_steer"]
models = ["twotrack", "mb"]
modes = ["ekf", "paper"]
seeds = { start = 0, count = 125000 }
"""
HUGE = """
name = "huge"
[sweep]
scenarios = ["paper_braking_in_turn"]
seeds = { start = 0, count = 1000000000000 }
[spread]
samples = 100000
mass = 0.1
"""


@pytest.mark.parametrize(("text", "count"), [(MILLION, "1,000,000"),
                                             (HUGE, "100,000,000,000,000,000")])  # fmt: skip
def test_a_spec_too_large_is_refused_before_it_is_built(tmp_path, text, count):
    path = tmp_path / "big.toml"
    path.write_text(text)
    load_spec(_small(tmp_path))  # the imports, before the measurement
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(ConfigError) as err:
            load_spec(path)
        wall = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = str(err.value)
    assert f"describes {count} runs" in msg and f"{MAX_RUNS:,}" in msg and "\n" not in msg
    assert wall < 5.0  # generous; it takes about a millisecond
    assert peak < 20e6  # [bytes]


def _small(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text('[sweep]\nscenarios = ["step_steer"]\nseeds = [0, 1]\n')
    return path


def test_the_count_is_the_product_of_the_sweep_sizes():
    doc = {"sweep": {"scenarios": ["a", "b"], "seeds": {"start": 3, "count": 7},
                     "modes": ["ekf", "paper", "extended"]},
           "spread": {"samples": 4}}  # fmt: skip
    assert sweep_size(doc) == (2 * 7 * 3 * 4, "2 x 3 x 7 x 4")


def test_a_spec_at_the_limit_is_expanded(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('[sweep]\nscenarios = ["step_steer"]\nmodes = ["paper"]\n'
                    'seeds = { start = 0, count = 300 }\n')  # fmt: skip
    spec = load_spec(path)
    assert len(spec.cells) == 300 == len({c.run_id for c in spec.cells})


def test_the_help_states_the_limit_of_the_spec_module():
    from vecu.tools.cli.commands import campaign

    assert campaign.MAX_RUNS == campaign_spec.MAX_RUNS
    assert f"{MAX_RUNS:,}" in campaign.DESCRIPTION


def test_a_store_without_rows_writes_no_file(tmp_path):
    from vecu.tools.campaign.store import RESULTS, ResultStore

    store = ResultStore(tmp_path)
    store.flush()
    assert not (tmp_path / RESULTS).exists()


def test_an_empty_results_file_of_an_older_version_reads_as_no_rows(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from vecu.tools.campaign.store import RESULTS, ResultStore

    pq.write_table(pa.table({}), tmp_path / RESULTS)  # what an interrupted campaign left
    assert ResultStore(tmp_path).done == set()
