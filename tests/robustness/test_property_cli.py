"""Every subcommand against generated bad arguments and files (issue 23): the promise that a
user's mistake is one sentence on stderr with exit status 2, never a traceback, that no input
is changed and that memory stays bounded, checked with hypothesis.

The subcommands and their options come from the CLI's own parser (``propcases.commands``): a
subcommand without a cheap command line in ``propcases.BASES`` fails
``test_every_subcommand_is_covered`` by its name; a new option is classified from its parser
entry and fed like its kind. Each example takes one subcommand's base command line, sets one
option to a drawn bad value and runs ``vecu`` in this process (as the other robustness tests
do: the imports and the numba cache are paid once), in a folder of its own, with

* a timer (``CALL_TIMEOUT_S``): a call that hangs fails the test instead of the suite;
* the address space capped at its size before the call plus ``AS_HEADROOM`` (a runaway
  allocation is a MemoryError, a traceback, a failure) and the peak of resident memory
  during the call (``/proc/self/status`` VmHWM, reset before) below ``RSS_BOUND``;
* stderr as a real process has it: what the command prints, every log record of WARNING or
  above (``logging.basicConfig`` would print each as a line) and every warning Python would
  show by default (2 lines each on a real stderr).

Expected exit status, per case:

* 2 for a number no option takes (NaN, infinities, not a number, negative, beyond any range:
  ``propcases.bad_numbers``), a text given to an option with choices, an input file that is
  binary, not UTF-8, a folder, missing or under a file, an output under a file or a folder
  where a file goes (a file where a folder goes): none of these can be valid (but bytes put
  before a zip archive, the FMU, leave it readable: ``propcases.BINARY``);
* 0, 1 or 2 for an input that may happen to be valid: empty, cut short, a number replaced
  (NaN, 1e999, -1, ...), a line of up to 200 kB (the bench: 2 MB), control characters, a
  file of another kind, free text (``--channel`` of any name is a channel; an empty
  ``--faults`` spec is no faults); the test judges what the command says, not the verdict
  (``vecu mapping check`` has a verdict 3 besides: ``propcases.VERDICTS``).

For every case: no traceback; exit 2 is exactly one line (the compile notice of a cold numba
cache aside, as ``robust_helpers.one_sentence`` counts), for a never valid input naming the
option or the file; every stderr line printable and at most ``MAX_LINE_CHARS`` long (a
file's content is quoted as a bounded excerpt); every file that existed before the call byte
for byte unchanged. Where the work of a long command begins once its inputs are read
(identify's simulations and fits, a campaign's dask cluster, the report's figures:
``propcases.WORK``) the call is cut there and counted as exit 0; ``test_the_base_command_
line_runs`` shows every base valid, so an exit 2 is the drawn value's.
``test_a_real_process_starts_and_ends_under_2_gb`` runs two command lines in a fresh process
with its address space capped at 2 GB (numba and llvmlite start under it) and reads the real
stderr; ``RUSAGE_CHILDREN`` gives its peak of resident memory.

CI: a few examples per subcommand (``derandomize``: the same ones every run), about a minute
on two cores. ``VECU_PROPERTY_EXAMPLES=N`` runs N random examples per subcommand instead
(a bench: 300 take about 13 minutes here).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import os
import resource
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
import propcases as pc
from inprocess import AS_HEADROOM, CALL_TIMEOUT_S, Outcome, WorkReached, call
from robust_helpers import WATCH

with warnings.catch_warnings():  # imported by hypothesis's report of a failure: libcst
    warnings.simplefilter("ignore", DeprecationWarning)  # warns (an internal error then)
    with contextlib.suppress(ImportError):
        import hypothesis.extra._patching  # noqa: F401

EXAMPLES = int(os.environ.get("VECU_PROPERTY_EXAMPLES") or 0)
SETTINGS = settings(
    max_examples=EXAMPLES or 6,
    deadline=None,
    derandomize=not EXAMPLES,
    database=None,
    suppress_health_check=list(HealthCheck),
    phases=(Phase.explicit, Phase.generate, Phase.shrink),  # explain: slow, and it warns
)
LONG_LINE = 2_000_000 if EXAMPLES else 200_000  # [chars] longest line put in a file
RSS_BOUND = 1 << 30  # [bytes] resident memory a call may add at its peak
MAX_LINE_CHARS = 1200
_channels = itertools.count()


# --- the examples' files -----------------------------------------------------------------
@pytest.fixture(scope="module")
def session_samples(tmp_path_factory) -> dict[str, Path]:
    """The samples made by vecu itself: a run folder (its log has the truth frames), a
    bench result, an FMU (a zip with a model description), an empty campaign folder."""
    d = tmp_path_factory.mktemp("samples")
    run = d / "run"
    r = call(["run", "--duration", "0.3", "--no-report", "--no-progress", "--out", str(run)], d)
    assert r.rc in (0, 1) and r.raised is None, r.err
    r = call(["bench", "--quick", "--only", "codec", "--no-progress", "--out", str(d / "b.json")],
             d)  # fmt: skip
    assert r.rc == 0, r.err
    with zipfile.ZipFile(d / "e.fmu", "w") as z:
        z.writestr("modelDescription.xml", FMU_XML)
    (d / "camp").mkdir()
    return {"run": run, "runlog": run / "traffic.log", "benchjson": d / "b.json",
            "fmu": d / "e.fmu", "campdir": d / "camp"}  # fmt: skip


FMU_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="t" guid="{0}" generationTool="t">
  <CoSimulation modelIdentifier="t"/>
  <ModelVariables>
    <ScalarVariable name="theta" valueReference="0" causality="parameter" variability="fixed">
      <Real start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


class Example:
    """One example's folder: the samples its command line names, copied in."""

    def __init__(self, root: Path, samples: dict[str, Path | str]) -> None:
        self.dir = root
        self.samples = samples
        root.mkdir(parents=True)

    def sample(self, name: str) -> Path:
        dst = self.dir / f"{name}{pc.TEXT_SUFFIX.get(name, '')}"
        return dst if dst.exists() else pc.copy_sample(name, self.samples[name], self.dir)

    def fill(self, words: list[str]) -> list[str]:
        out = []
        for w in words:
            if w == "\0":
                out.append(w)
                continue
            w = w.replace("{out}", str(self.dir)).replace("{chan}", f"prop{next(_channels)}")
            if w.startswith("{") and w.endswith("}"):
                w = str(self.sample(w[1:-1]))
            out.append(w)
        return out

    def sample_bytes(self, name: str) -> bytes:
        src = self.samples[name]
        if isinstance(src, str):
            return src.encode()
        return b"" if src.is_dir() else src.read_bytes()

    def fingerprint(self) -> dict[str, str]:
        return {
            str(p.relative_to(self.dir)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(self.dir.rglob("*"))
            if p.is_file() and not p.is_symlink()
        }


def bad_input(ex: Example, opt: pc.Option, bad: pc.BadFile) -> Path:
    """The bad file (or folder) for input option ``opt``."""
    suffix = pc.TEXT_SUFFIX.get(opt.reads, ".toml")
    src = ex.samples[opt.reads]
    if isinstance(src, Path) and src.is_dir():  # a folder input: spoil one of its files
        if bad.variant in ("missing", "folder", "under_file"):
            return bad.write(b"", ex.dir / "bad_folder")
        folder = pc.copy_sample("bad_run", src, ex.dir)
        files = sorted(p for p in folder.rglob("*") if p.is_file())
        if not files or bad.variant == "wrong_kind":
            return folder
        member = files[bad.seed % len(files)]
        data = member.read_bytes()
        member.unlink()
        bad.write(data, member)
        return folder
    if bad.variant == "wrong_kind":
        other = ex.samples[bad.other]
        if isinstance(other, Path) and other.is_dir():
            return pc.copy_sample("other_" + bad.other, other, ex.dir)
        return bad.write(ex.sample_bytes(bad.other), ex.dir / f"bad{suffix}")
    return bad.write(ex.sample_bytes(opt.reads), ex.dir / f"bad{suffix}")


def bad_output(ex: Example, opt: pc.Option, how: str, base: list[str]) -> Path:
    default = {"--log": "out.log", "--junit": "out.xml"}.get(opt.name, "out.json")
    given = base[base.index(opt.name) + 1] if opt.name in base else default
    name = Path(given).name
    if how == "under_file":
        (ex.dir / "blocker").write_text("a file\n")
        return ex.dir / "blocker" / name
    p = ex.dir / f"taken_{name}"
    if how == "folder":
        p.mkdir()
    else:
        p.write_text("a file\n")
    return p


# --- the tests ---------------------------------------------------------------------------
COMMANDS = pc.commands()


def test_every_subcommand_is_covered():
    missing = sorted(set(COMMANDS) - set(pc.BASES))
    stale = sorted(set(pc.BASES) - set(COMMANDS))
    assert not missing, f"subcommands without a base command line in propcases.BASES: {missing}"
    assert not stale, f"propcases.BASES names subcommands the parser lacks: {stale}"


@pytest.fixture
def cut_work(monkeypatch):
    def arm(cmd: str) -> None:
        def reached(*a, **_k):
            close = getattr(a[0], "close", None) if a else None
            if callable(close):  # a run's buses: shut down as its own run() would
                close()
            raise WorkReached

        for target in pc.WORK.get(cmd, ()):
            monkeypatch.setattr(target, reached)

    return arm


class Samples(dict):
    def __repr__(self) -> str:  # the falsifying example stays readable
        return "samples"


@pytest.fixture
def samples(session_samples) -> dict[str, Path | str]:
    return Samples({**pc.SAMPLES, **session_samples})


@pytest.mark.parametrize("cmd", sorted(pc.BASES))
def test_the_base_command_line_runs(cmd, samples, tmp_path, cut_work):
    """Each base is valid (exit 0 or 1): an exit 2 of an example is the bad value's."""
    cut_work(cmd)
    ex = Example(tmp_path / "ex", samples)
    for words in [pc.BASES[cmd], *(v for (c, _), v in pc.CONTEXTS.items() if c == cmd)]:
        r = call(ex.fill(words), ex.dir)
        assert r.raised is None, (words, r.raised)
        expect = (0, 1, 2) if words[:2] == ["campaign", "report"] else (0, 1)
        assert r.rc in expect, (words, r.err)


def _value(data, ex: Example, opt: pc.Option, base: list[str]) -> tuple[str, bool, str]:
    """(the value, whether it can never be valid, what the error line must name)."""
    if opt.kind == "number":
        return data.draw(pc.bad_numbers(opt), label="number"), True, opt.name
    if opt.kind == "text":
        return data.draw(pc.bad_text(opt), label="text"), bool(opt.choices), ""
    if opt.kind.startswith("output"):
        how = data.draw(pc.bad_output(opt.kind), label="output")
        return str(bad_output(ex, opt, how, base)), True, opt.name
    bad = data.draw(pc.bad_files(LONG_LINE), label="file")
    path = bad_input(ex, opt, bad)
    never = bad.variant in pc.ALWAYS_BAD
    if opt.reads in pc.BINARY and bad.variant in ("binary", "latin1"):
        never = False  # bytes before a zip archive leave it readable
    return str(path), never, path.name


def judge(r: Outcome, argv: list[str], never_valid: bool, name: str, opt: pc.Option,
          cmd: str) -> None:  # fmt: skip
    shown = " ".join(a if len(a) < 200 else a[:200] + "..." for a in argv)
    assert r.raised is None, f"vecu {shown} raised {type(r.raised).__name__}: {r.raised}"
    assert "Traceback" not in r.err + r.out, r.err[-2000:]
    valid = (0, 1, 2, *pc.VERDICTS.get(cmd, ()))
    assert r.rc in ((2,) if never_valid else valid), (shown, r.rc, r.err[-2000:])
    assert not r.foreign, (shown, r.foreign)  # numpy's RuntimeWarning, cantools' log lines
    for line in r.lines:
        assert len(line) <= MAX_LINE_CHARS, (shown, len(line), line[:300])
        assert line.isprintable(), (shown, line[:300])
    if r.rc == 2:
        assert len(r.lines) == 1, (shown, r.lines)
    if r.rc == 2 and never_valid:  # a file of another kind may be refused for the others'
        names = {n for n in (name, opt.name) if n}
        assert not names or any(n in r.lines[0] for n in names), (shown, names, r.lines[0])
    assert r.peak <= RSS_BOUND, (shown, r.peak)


@pytest.mark.parametrize("cmd", sorted(pc.BASES))
@SETTINGS
@given(data=st.data())
def test_bad_values(cmd, data, samples, tmp_path, cut_work):
    cut_work(cmd)
    parser = COMMANDS[cmd]
    opts = pc.options(parser, cmd)
    opt = data.draw(st.sampled_from(opts), label="option")
    base = pc.CONTEXTS.get((cmd, opt.name), pc.BASES[cmd])
    ex = Example(tmp_path / f"ex{next(_channels)}", samples)
    value, never_valid, name = _value(data, ex, opt, base)
    slot = "\0"  # the value goes in after the samples are filled in
    argv = [value if w == slot else w for w in ex.fill(pc.with_value(base, opt, slot))]
    before = ex.fingerprint()
    r = call(argv, ex.dir)
    judge(r, argv, never_valid, name, opt, cmd)
    after = ex.fingerprint()
    changed = [p for p, h in before.items() if after.get(p) != h]
    assert not changed, f"inputs changed by vecu {' '.join(argv)[:300]}: {changed}"


REAL = {  # (command line, the exit statuses it may end with)
    "a short run": (["run", "--duration", "0.02", "--no-report", "--no-progress", "--out", "r"],
                    (0, 1)),
    "a binary --params": (["run", "--params", "bin.toml", "--duration", "0.02"], (2,)),
}  # fmt: skip


@pytest.mark.parametrize("case", list(REAL))
def test_a_real_process_starts_and_ends_under_2_gb(case, tmp_path):
    """The same promises in a fresh process whose address space is capped at 2 GB: numba
    and llvmlite start under it, stderr is what a user sees (the real logging and warnings)."""
    argv, codes = REAL[case]
    (tmp_path / "bin.toml").write_bytes(b"\x89PNG\x00\x9c\xff")

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (AS_HEADROOM, AS_HEADROOM))

    env = {**os.environ, "PYTHONPATH": str(pc.ROOT)}
    res = subprocess.run(
        [sys.executable, "-m", "vecu.tools.cli", *argv], cwd=tmp_path, env=env, preexec_fn=cap,
        capture_output=True, text=True, timeout=CALL_TIMEOUT_S,
    )  # fmt: skip
    assert res.returncode in codes, res.stderr[-2000:]
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not any(w in ln for w in WATCH)]
    assert res.returncode != 2 or len(lines) == 1, lines
    assert (tmp_path / "bin.toml").read_bytes() == b"\x89PNG\x00\x9c\xff"
    assert resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 < AS_HEADROOM
