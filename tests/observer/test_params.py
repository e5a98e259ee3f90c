"""Parameter files: the shipped ones load; a bad value is one clear ConfigError sentence."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vecu.common.errors import ConfigError
from vecu.ecu.observer import available_params, load_params
from vecu.ecu.observer import params as P

SHIPPED = P.PARAMS_DIR / "cr_vehicle2.toml"


def _write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "car.toml"
    f.write_text(text, encoding="utf-8")
    return f


def _edited(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    """The shipped file with each ``key = ...`` line replaced by ``new`` ("" deletes it)."""
    text = SHIPPED.read_text(encoding="utf-8")
    for key, new in edits:
        text, n = re.subn(rf"^{key} = .*$", new, text, count=1, flags=re.M)
        assert n == 1, key
    return _write(tmp_path, text)


def test_shipped_files_load_and_flatten():
    assert {"cr_vehicle2", "peugeot406"} <= set(available_params())
    for name in available_params():
        vp = load_params(name)
        arr = vp.to_array()
        assert arr.shape == (P.N_P_ALL,) and arr.dtype == np.float64 and np.all(np.isfinite(arr))
        share = vp.roll_share_front if vp.roll_share_front >= 0 else vp.lr / vp.wheelbase
        assert arr[P.P_ROLL_SHARE_F] == pytest.approx(share)
        assert arr[P.P_EXT_H] == pytest.approx(
            vp.load_height if vp.load_height > 0 else vp.cg_height
        )
        assert np.all(arr[P.P_GPEAK : P.P_GPEAK + 4] > 0.05)


def test_cr_vehicle2_matches_commonroad_set_2():
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    cr = parameters_vehicle2()
    vp = load_params("cr_vehicle2")
    assert vp.mass == pytest.approx(cr.m)
    assert vp.izz == pytest.approx(cr.I_z)
    assert (vp.lf, vp.lr) == (pytest.approx(cr.a), pytest.approx(cr.b))
    assert vp.half_track_front == pytest.approx(cr.T_f / 2)
    assert vp.half_track_rear == pytest.approx(cr.T_r / 2)
    assert vp.cg_height == pytest.approx(cr.h_cg)
    assert vp.inertia == (pytest.approx(cr.I_y_w),) * 4
    assert vp.rolling_radius == (pytest.approx(cr.R_w),) * 4


def test_derived_defaults():
    vp = load_params("peugeot406")  # sets neither roll_share_front nor load_height
    arr = vp.to_array()
    assert arr[P.P_ROLL_SHARE_F] == pytest.approx(vp.lr / vp.wheelbase)
    assert arr[P.P_EXT_H] == vp.cg_height
    assert arr[P.P_DRAG] == pytest.approx(0.5 * 1.2 * 0.62)


def test_per_axle_and_per_wheel_values(tmp_path):
    f = _edited(tmp_path, ("inertia", "inertia = [1.5, 1.9]"))
    assert load_params(f).inertia == (1.5, 1.5, 1.9, 1.9)
    f = _edited(tmp_path, ("c1", "c1 = [1.1, 1.2, 1.3, 1.4]"))
    assert load_params(f).c1 == (1.1, 1.2, 1.3, 1.4)


@pytest.mark.parametrize(
    ("edits", "words"),
    [
        ([("mass", "")], ["missing key 'mass'", "[vehicle]", "kg"]),
        ([("mass", 'mass = "heavy"')], ["vehicle.mass", "must be a number"]),
        ([("mass", "mass = -5.0")], ["vehicle.mass", "-5.0", "outside", "kg"]),
        ([("theta", "theta = true")], ["observer.theta", "must be a number", "bool"]),
        ([("integrator", 'integrator = "leapfrog"')], ["observer.integrator", "rk4"]),
        ([("inertia", "inertia = [1.7, 1.7, 1.7]")], ["wheels.inertia", "list of 3"]),
        ([("sigma_x", "sigma_x = 0.0")], ["tire.sigma_x", "outside"]),
        ([("c3", "c3 = 0.4\nc9 = 1.0")], ["unknown key 'c9'", "[tire]"]),
        ([("c2", "c2 = 0.6"), ("c3", "c3 = 1.0")], ["no rising branch", "c3 = 1"]),
        ([("ext_gain_vy", "ext_gain_vy = 1.5")], ["observer.ext_gain_vy", "outside"]),
        ([("ext_gain_vx", "ext_gain_vx = 1.0")], ["observer.ext_gain_vx", "outside"]),
        ([("ext_sigma_x", "ext_sigma_x = [1.0, 0.0]")], ["observer.ext_sigma_x", "outside"]),
        ([("ax_offset_tau", "ax_offset_tau = -1.0")], ["observer.ax_offset_tau", "outside"]),
    ],
)
def test_bad_values_give_one_clear_sentence(tmp_path, edits, words):
    f = _edited(tmp_path, *edits)
    with pytest.raises(ConfigError) as exc:
        load_params(f)
    msg = str(exc.value)
    assert str(f) in msg
    for w in words:
        assert w in msg, msg
    assert msg.endswith(".") and "\n" not in msg


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match=r"does not exist.*cr_vehicle2"):
        load_params("no_such_car")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_params(_write(tmp_path, "mass = = 3"))


def test_shipped_files_are_documented_toml():
    for name in available_params():
        doc = tomllib.loads((P.PARAMS_DIR / f"{name}.toml").read_text(encoding="utf-8"))
        assert doc["source"]
