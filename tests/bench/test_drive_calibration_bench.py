"""The drive-calibration bench's data sheet is the one a user would write for the car.

``tools.bench.drive_calibration.sheet_for``: the sheet loads through the identify command's
own reader; the drive layout is the car's (CommonRoad vehicle 1 drives its front axle, 2 its
rear: a wrong one made identify fit a negative slip stiffness); the CG height is the whole
car's (the sprung mass's and the unsprung masses' at the wheel centres), not the sprung
mass's alone, with the stated error on top; the mass carries its error.
"""

from __future__ import annotations

import pytest
from vehiclemodels.parameters_vehicle1 import parameters_vehicle1
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

from vecu.tools.bench.drive_calibration import markdown, sheet_for
from vecu.tools.identify.drive.sheet import load_sheet

CARS = [(1, parameters_vehicle1, "FWD"), (2, parameters_vehicle2, "RWD")]


@pytest.mark.parametrize(("vehicle", "params", "drive"), CARS)
def test_the_sheet_is_the_cars_with_the_stated_errors(tmp_path, vehicle, params, drive):
    f = tmp_path / "sheet.toml"
    f.write_text(sheet_for(vehicle, mass_error=0.02, cg_error=0.10))
    s = load_sheet(f)
    p = params()
    assert s.drive == drive
    assert s.mass == pytest.approx(p.m * 1.02, rel=1e-3)
    whole = (p.m_s * p.h_s + (p.m_uf + p.m_ur) * p.R_w) / p.m
    assert s.cg_height == pytest.approx(whole * 1.10, abs=2e-3)
    assert s.cg_height < p.h_s * 1.10 - 0.01, "the sprung mass's height is not the car's"
    # the axle loads a weighbridge reads: the front axle carries its unsprung mass and the
    # sprung mass's share b / L (a, b locate the sprung mass's CG, not the car's)
    wb = p.a + p.b
    front = p.m_s * p.b / wb + p.m_uf
    assert s.lf == pytest.approx(wb * (1.0 - front / p.m), abs=1e-3)
    assert abs(s.lf - p.a) > 0.01, "the sprung mass's CG is not the car's"


def test_the_table_gives_the_ratio_of_drive_to_truth():
    m = {"vx_max_abs_err": 0.04, "vy_max_abs_err": 0.1}
    cells = [
        {"vehicle": 1, "scenario": "s", "column": "ekf drive", "metrics": m},
        {
            "vehicle": 1,
            "scenario": "s",
            "column": "ekf truth",
            "metrics": {**m, "vy_max_abs_err": 0.05},
        },
        {"vehicle": 1, "scenario": "s", "column": "paper", "metrics": m},
    ]
    from vecu.tools.bench.drive_calibration import worst

    md = markdown({"cells": cells, "worst": worst(cells, (1,))}, (1,))
    row = next(line for line in md.splitlines() if "drive / truth" in line)
    assert "| 1.00x | 2.00x |" in row, row
