"""Fixtures of the replay tests: the fixcar files (tests/data/replay/) and variants of them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from vecu.tools.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "replay"


@dataclass
class Fixcar:
    log: Path
    dbc: Path
    mapping: Path
    tmp: Path

    def mapping_with(self, old: str, new: str, name: str = "variant.toml") -> Path:
        """The fixcar mapping with one text replaced (the replaced text must be there)."""
        text = self.mapping.read_text()
        assert old in text, old
        p = self.tmp / name
        p.write_text(text.replace(old, new))
        return p

    def log_with(self, lines, name: str = "variant.log") -> Path:
        p = self.tmp / name
        p.write_text("\n".join(lines) + "\n")
        return p

    @staticmethod
    def one_sentence(err: str) -> str:
        """The single error line of a failed command (asserts there is exactly one)."""
        errors = [x for x in err.strip().splitlines() if ": error: " in x]
        assert len(errors) == 1 and "Traceback" not in err, err
        return errors[0]

    def lines(self) -> list[str]:
        return self.log.read_text().splitlines()

    def replay(self, capsys, *extra: str, log: Path | None = None, mapping: Path | None = None):
        """``vecu replay`` on the fixcar (or a variant): (exit status, stdout, stderr)."""
        out = self.tmp / "out"
        rc = main(["replay", str(log or self.log), "--dbc", str(self.dbc), "--mapping",
                   str(mapping or self.mapping), "--out", str(out), *extra])  # fmt: skip
        cap = capsys.readouterr()
        return rc, cap.out, cap.err


@pytest.fixture
def fixcar(tmp_path) -> Fixcar:
    return Fixcar(DATA / "fixcar.log", DATA / "fixcar.dbc", DATA / "fixcar.toml", tmp_path)
