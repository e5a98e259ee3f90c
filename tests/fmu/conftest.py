"""The FMU built once per test session (pythonfmu: about a second)."""

from __future__ import annotations

from pathlib import Path

import pytest

from vecu.tools.fmu.build import build_fmu


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_fmu(tmp_path_factory.mktemp("fmu") / "vecu_ecu.fmu")
