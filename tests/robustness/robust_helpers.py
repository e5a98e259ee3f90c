"""Helpers of the robustness tests (imported with ``sys.path``: the tests folders are not
packages): call ``vecu`` in process, judge its stderr, fingerprint files (an input must be
byte-for-byte intact after any call)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from vecu.tools.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"
LOG = DATA / "inspect" / "frames.log"  # 9 frames of our bus, candump -L


class Call:
    """``vecu ARGV`` in process: exit status, stdout, stderr."""

    def __init__(self, capsys: pytest.CaptureFixture[str]) -> None:
        self.capsys = capsys

    def __call__(self, argv: list) -> tuple[int, str, str]:
        self.capsys.readouterr()
        rc = main([str(a) for a in argv])
        out, err = self.capsys.readouterr()
        return rc, out, err


NOTICE = ": compiling the numerical kernels"
# the compile watch's lines (tools.cli.compilewatch): alive every 10 s, and the compile's end
WATCH = (NOTICE, ": still compiling (", ": compiled in ")


def one_sentence(err: str, *needles: str) -> str:
    """The single line of ``err`` (no traceback), holding every needle."""
    assert "Traceback" not in err, err
    # the compile notice of a cold numba cache (tools.cli.progress) and its watch's lines are
    # information, not the error
    lines = [ln for ln in err.strip().splitlines() if not any(w in ln for w in WATCH)]
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def leftovers(folder: Path) -> list[str]:
    """Temporary files of ``tools.cli.fileio`` (``.NAME.tmp-...``) or lock files left behind."""
    return sorted(p.name for p in Path(folder).rglob(".*") if ".tmp-" in p.name or "lock" in p.name)
