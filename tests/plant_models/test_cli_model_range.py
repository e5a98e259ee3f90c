"""A user's scenario that drives the multi-body model out of its range: one sentence, exit 2."""

from __future__ import annotations

from pathlib import Path

import vecu.plant.scenarios  # noqa: F401  (loads plant.scenarios for the name plant)
from vecu import plant
from vecu.tools.cli import main


def test_spinning_scenario_is_a_one_line_error(tmp_path, capsys):
    src = Path(plant.scenarios.__file__).with_name("sine_with_dwell.toml").read_text()
    spin = src.replace('name = "sine_with_dwell"', 'name = "spin"')
    spin = spin.replace("amplitude = 50.0", "amplitude = 90.0")  # 90 deg at 80 km/h: it spins
    path = tmp_path / "spin.toml"
    path.write_text(spin)
    assert main(["plant", "--scenario", str(path), "--lockstep", "--duration", "5"]) == 2
    # (a cold numba cache adds its one-line compile notice first: information, not the error)
    err = [
        ln
        for ln in capsys.readouterr().err.strip().splitlines()
        if ": compiling the numerical kernels" not in ln
    ]
    assert len(err) == 1 and "cannot continue" in err[0] and "Traceback" not in err[0]
