"""Fixtures of the robustness tests: ``vecu`` called in process, bad config files."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import Call


@pytest.fixture
def vecu(capsys) -> Call:
    return Call(capsys)


@pytest.fixture
def bad_files(tmp_path) -> dict[str, Path]:
    """Config files a user may give by mistake: binary, not UTF-8, a folder (all .toml)."""
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    latin = tmp_path / "latin1.toml"
    latin.write_bytes('name = "d\xe9j\xe0 vu"\n'.encode("latin-1"))
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    return {"binary": binary, "latin1": latin, "folder": folder}


@pytest.fixture
def no_work(monkeypatch):
    def arm(target: str) -> None:
        def started(*_a, **_k):
            raise AssertionError(f"{target} ran: the output was not checked first")

        monkeypatch.setattr(target, started)

    return arm
