"""The plant's two-track model and the ECU's open-loop model are the same equations.

Two independent implementations of the paper's BO model (eq. 1-17 with the SPEC errata):
``plant.models.twotrack`` (the plant, another supplier) and ``ecu.observer.open_loop_step``
(the ECU's model). A test may import both sides. Driven by the same resultant torques and
road-wheel angles (those of a plant run, step by step), with the same vehicle values (the
observer's parameter file with the plant's ``[twotrack]`` values written over it) and both fed
back their own kinematic accelerations into the loads (eq. 16, one-step lag), every state and
load agrees to ``REL_TOL`` of its range over whole scenarios.

Measured: worst 6e-13 relative (Fx of step_steer); the two differ only in rounding (the order
of a few sums, the eq. 16 coefficients precomputed by the plant).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from vecu.ecu import observer
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.params import P_INTEGRATOR, PARAMS_DIR, params_from_dict
from vecu.plant import scenarios
from vecu.plant.models.twotrack_params import TwoTrackParams, load_twotrack_params
from vecu.plant.truth import WHEELS

REL_TOL = 1e-9  # [-] of each series' largest magnitude
RK4 = 1.0


def observer_params_like(tt: TwoTrackParams) -> np.ndarray:
    """The observer's parameter array of cr_vehicle2 with the plant's two-track values."""
    doc = tomllib.loads((PARAMS_DIR / "cr_vehicle2.toml").read_text(encoding="utf-8"))
    veh, whl, tire, obs = doc["vehicle"], doc["wheels"], doc["tire"], doc["observer"]
    for key in ("mass", "izz", "lf", "lr", "half_track_front", "half_track_rear", "cg_height"):
        veh[key] = getattr(tt, key)
    veh["gravity"], veh["drag_area"], veh["air_density"] = tt.gravity, tt.drag_area, tt.air_density
    whl["inertia"] = list(tt.wheel_inertia)
    whl["rolling_radius"] = list(tt.rolling_radius)
    whl["loaded_radius"] = list(tt.loaded_radius)
    for key in ("c1", "c2", "c3", "sigma_x", "sigma_y"):
        tire[key] = list(getattr(tt, key))
    tire["g_max"] = tt.slip_max
    obs["slip_speed_min"] = tt.slip_speed_min
    p = params_from_dict(doc, "cr_vehicle2 with the plant's values").to_array()
    p[P_INTEGRATOR] = RK4
    return p


def ecu_open_loop(rec: dict, p: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """``ecu.observer.open_loop_step`` driven by the plant run's torques and wheel angles."""
    n = rec["t"].size
    x, u, y = observer.new_state(), observer.new_input(), observer.new_output()
    observer.observer_init(x, p, float(rec["vx"][0]))
    observer.open_loop_step(x, np.zeros(4), u, p, 0.0, y)  # outputs of the initial state
    u[S.AX], u[S.AY] = y[S.AX_MODEL], y[S.AY_MODEL]
    out = {k: np.empty(n) for k in _keys()}
    torque = np.empty((n, 4))
    delta = np.empty((n, 4))
    for k, w in enumerate(WHEELS):
        torque[:, k] = rec[f"torque_{w}"]
        delta[:, k] = rec[f"delta_{w}"]
    for i in range(n):
        if i:  # row i of the record is the state after plant step i, driven by row i's inputs
            u[S.DELTA : S.DELTA + 4] = delta[i]
            observer.open_loop_step(x, torque[i], u, p, dt, y)
            u[S.AX], u[S.AY] = y[S.AX_MODEL], y[S.AY_MODEL]
        out["vx"][i], out["vy"][i], out["yaw_rate"][i] = x[S.VX], x[S.VY], x[S.R]
        out["yaw"][i], out["sideslip"][i] = x[S.PSI], y[S.SIDESLIP]
        out["ax"][i], out["ay"][i] = y[S.AX_MODEL], y[S.AY_MODEL]
        for k, w in enumerate(WHEELS):
            out[f"omega_{w}"][i] = x[S.W + k]
            out[f"fx_{w}"][i] = x[S.FX + k]
            out[f"fy_{w}"][i] = x[S.FY + k]
            out[f"fz_{w}"][i] = y[S.FZ + k]
    return out


def _keys() -> list[str]:
    chassis = ["vx", "vy", "yaw_rate", "yaw", "sideslip", "ax", "ay"]
    return chassis + [f"{q}_{w}" for q in ("omega", "fx", "fy", "fz") for w in WHEELS]


def relative_differences(rec: dict, ecu: dict) -> dict[str, float]:
    """max |plant - ecu| / max |ecu| per series (floor 1e-3 for series that stay near 0)."""
    return {k: float(np.abs(rec[k] - ecu[k]).max() / max(np.abs(ecu[k]).max(), 1e-3)) for k in ecu}


@pytest.mark.parametrize("name", scenarios.names())
def test_plant_two_track_equals_the_ecu_open_loop_model(record, name):
    rec, sim = record(name, "twotrack")
    assert sim.scenario.vehicle == 2  # the observer's parameter file for the overlay
    p = observer_params_like(load_twotrack_params(sim.scenario.vehicle))
    ecu = ecu_open_loop(rec, p, sim.dt)
    rel = relative_differences(rec, ecu)
    worst = max(rel, key=rel.get)
    assert rel[worst] < REL_TOL, f"{worst}: {rel[worst]:.3g} relative"
    # The manoeuvre exercised the terms: tire forces and load transfer; turning when steered.
    forces = [np.abs(rec[f"{q}_{w}"]).max() for q in ("fx", "fy") for w in WHEELS]
    assert max(forces) > 300.0 and np.ptp(rec["fz_FL"]) > 300.0
    if np.abs(rec["swa"]).max() > 0.0:
        assert np.abs(rec["yaw_rate"]).max() > 0.05 and np.abs(rec["fy_FL"]).max() > 300.0


def test_the_overlay_really_carries_the_plant_values():
    tt = load_twotrack_params(2)
    p = observer_params_like(tt)
    from vecu.ecu.observer.params import P_C1, P_EF, P_IZZ, P_M, P_SIGY

    assert p[P_M] == tt.mass and p[P_IZZ] == tt.izz and p[P_EF] == tt.half_track_front
    assert tuple(p[P_C1 : P_C1 + 4]) == tt.c1 and tuple(p[P_SIGY : P_SIGY + 4]) == tt.sigma_y


def test_the_worst_difference_is_rounding(record):
    """Print-free figure for the report: the worst relative difference over all scenarios."""
    worst = 0.0
    for name in scenarios.names():
        rec, sim = record(name, "twotrack")
        p = observer_params_like(load_twotrack_params(sim.scenario.vehicle))
        worst = max(worst, *relative_differences(rec, ecu_open_loop(rec, p, sim.dt)).values())
    assert worst < 1e-11
