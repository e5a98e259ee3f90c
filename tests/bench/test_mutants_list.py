"""The mutation list of ``tools.bench.mutants`` stays runnable: every mutation's source text
occurs exactly once in its file of the current code, and every test node id that must kill it
exists (pytest collects it). The mutations themselves are not run here (a numba compile and
its tests each: ``python3 -m vecu.tools.bench.mutants``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vecu.tools.bench import mutants as M

MUTANTS = M.load_mutants()


def test_the_list_has_the_reviews_survivors_and_unique_ids():
    assert len(MUTANTS) >= 23
    assert len({m.id for m in MUTANTS}) == len(MUTANTS)


@pytest.mark.parametrize("m", MUTANTS, ids=[m.id for m in MUTANTS])
def test_each_mutation_text_occurs_exactly_once_in_its_file(m: M.Mutant):
    assert M.problems([m]) == []


def test_every_killing_test_node_exists():
    nodes = sorted({t for m in MUTANTS for t in m.tests})
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "--collect-only",
            "-q",
            "-n0",
            "-p",
            "no:cacheprovider",
            *nodes,
        ],
        cwd=M.ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    collected = [line.strip() for line in out.stdout.splitlines() if "::" in line]
    missing = [n for n in nodes if not M.matching(n, collected)]
    assert not missing, f"node ids that collect nothing: {missing}"


def test_a_list_whose_text_is_not_in_the_code_is_a_users_mistake(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[[mutant]]\nid = "nope"\ndescription = "x"\nfile = "ecu/runtime/quality.py"\n'
        'find = "this text is nowhere"\nreplace = "y"\ntests = ["tests/bench"]\n'
    )
    assert M.main(["--mutants", str(bad), "--list"]) == 2
    err = capsys.readouterr().err
    assert "occurs 0 times in ecu/runtime/quality.py" in err and len(err.splitlines()) == 1


def test_an_unknown_id_is_a_users_mistake(capsys):
    assert M.main(["--only", "no-such-mutation", "--list"]) == 2
    assert "no mutation 'no-such-mutation'" in capsys.readouterr().err


def test_a_selection_lists_its_mutations(capsys):
    first, second = MUTANTS[0].id, MUTANTS[1].id
    assert M.main(["--only", f"{first},{second}", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == [first, second]


def test_the_copy_leaves_out_version_control_and_caches(tmp_path):
    names = M._skip(str(M.ROOT), [".git", "__pycache__", "ecu", "tests", "vecu.egg-info", "runs"])
    assert names == {".git", "__pycache__", "vecu.egg-info", "runs"}
    assert M._skip(str(M.ROOT / "tests"), ["runs.py", "runs", "x.pyc"]) == {"x.pyc"}


@pytest.mark.parametrize(
    ("rc", "status"),
    [(0, "survived"), (1, "killed"), (2, "killed"), (4, "error"), (5, "error"), (None, "timeout")],
)
def test_pytest_exit_status_to_verdict(rc, status):
    assert M.verdict(rc) == status


def test_the_failed_node_ids_are_read_from_pytests_summary():
    out = (
        "....F\n=== short test summary info ===\n"
        "FAILED tests/a.py::test_x[wheel RL] - AssertionError: off - by far\n"
        "ERROR tests/b.py::test_y\nFAILED tests/c.py::test_z[1-2]\n1 failed in 2 s\n"
    )
    failed = M.FAILED_RE.findall(out)
    assert failed == [
        "tests/a.py::test_x[wheel RL]",
        "tests/b.py::test_y",
        "tests/c.py::test_z[1-2]",
    ]
    assert M.matching("tests/a.py::test_x", failed) == [failed[0]]
    assert M.matching("tests/", failed) == failed and M.matching("tests/d.py", failed) == []
