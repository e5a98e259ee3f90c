"""The [twotrack] table of the plant's parameter files: values, defaults, one-sentence errors."""

from __future__ import annotations

import tomllib

import pytest

from vecu.common.errors import ConfigError
from vecu.plant.actuators import load_plant_params
from vecu.plant.models import twotrack_eqs as E
from vecu.plant.models.twotrack_params import (
    PARAMS_DIR,
    load_twotrack_params,
    twotrack_params_from_dict,
)


def _doc(vehicle: int = 2) -> dict:
    return tomllib.loads((PARAMS_DIR / f"vehicle{vehicle}.toml").read_text(encoding="utf-8"))


def test_shipped_values_are_the_commonroad_vehicles():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    cr = parameters_vehicle2()
    tt = load_twotrack_params(2)
    assert (tt.mass, tt.izz, tt.lf, tt.lr, tt.cg_height) == (cr.m, cr.I_z, cr.a, cr.b, cr.h_cg)
    assert (tt.half_track_front, tt.half_track_rear) == (cr.T_f / 2, cr.T_r / 2)
    assert tt.wheel_inertia == (cr.I_y_w,) * 4 and tt.rolling_radius == (cr.R_w,) * 4
    assert tt.c1 == (1.2493,) * 4 and tt.c2 == (24.828,) * 4 and tt.c3 == (0.49011,) * 4
    assert (tt.gravity, tt.drag_area, tt.slip_speed_min, tt.slip_max) == (9.81, 0.0, 1.0, 1.0)


@pytest.mark.parametrize("vehicle", [1, 2, 3])
def test_the_actuators_still_load_the_same_files(vehicle):
    p = load_plant_params(vehicle)
    assert p.steering_ratio == 16.0 and p.brake_gain > 0.0
    assert load_twotrack_params(vehicle).mass > 1000.0


def test_the_arrays_place_the_wheels_iso():
    tt = load_twotrack_params(2)
    veh, wh = tt.arrays(0.012)
    assert veh[E.V_ROLL_RES] == 0.012 and veh[E.V_MASS] == tt.mass and veh[E.V_DRAG] == 0.0
    assert list(wh[:, E.W_POS_X]) == [tt.lf, tt.lf, -tt.lr, -tt.lr]
    ef, er = tt.half_track_front, tt.half_track_rear
    assert list(wh[:, E.W_POS_Y]) == [ef, -ef, er, -er]  # left wheels at y = +E


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.pop("mass"), r"field 'twotrack\.mass' is missing"),
        (lambda t: t.update(izz=-3.0), r"'twotrack\.izz' = -3\.0 is outside \[10\.0, 1000000\.0\]"),
        (lambda t: t.update(lf="1.2"), r"'twotrack\.lf' must be a number .* got str"),
        (lambda t: t.update(cg_height=True), r"'twotrack\.cg_height' must be a number"),
        (lambda t: t.update(c1=[1.0, 1.1, 1.2]), r"'twotrack\.c1' .* got a list of 3"),
        (lambda t: t.update(sigma_y=[0.1, 0.0]), r"'twotrack\.sigma_y' = 0\.0 is outside"),
        (lambda t: t.update(tyre=1), r"unknown field 'twotrack\.tyre'"),
        (
            lambda t: t.update(c3=[0.49, 0.49, 0.49, 1.9], c1=0.06),
            r"of wheel RR have no rising branch",
        ),
    ],
)
def test_a_bad_value_is_one_sentence_naming_the_key(edit, message):
    doc = _doc()
    edit(doc["twotrack"])
    with pytest.raises(ConfigError, match=message) as exc:
        twotrack_params_from_dict(doc, "vehicle2.toml")
    text = str(exc.value)
    assert text.startswith("vehicle2.toml: ") and "\n" not in text


def test_a_file_without_the_table_says_what_is_needed(tmp_path):
    doc = _doc()
    del doc["twotrack"]
    with pytest.raises(ConfigError, match=r"needs a \[twotrack\] table"):
        twotrack_params_from_dict(doc, "x.toml")
    with pytest.raises(ConfigError, match="available: 1, 2, 3"):
        load_twotrack_params(7)


def test_optional_keys_take_their_defaults():
    doc = _doc()
    for key in ("gravity", "drag_area", "slip_speed_min", "slip_max"):
        doc["twotrack"].pop(key, None)
    doc["twotrack"]["drag_area"] = 0.6
    tt = twotrack_params_from_dict(doc)
    assert (tt.gravity, tt.air_density, tt.slip_speed_min, tt.slip_max) == (9.81, 1.2, 1.0, 1.0)
    veh, _ = tt.arrays(0.0)
    assert veh[E.V_DRAG] == pytest.approx(0.5 * 1.2 * 0.6)
