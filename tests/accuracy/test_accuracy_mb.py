"""Accuracy regression per mode on the multi-body plant (never the two-track: the observer's own
model), realistic sensors, CommonRoad vehicle 2 (and 1 for the ekf mode on a sine with dwell),
on test-set scenarios (never tuned on).

Limits are 1.3 x the figures measured when they were set (``MEASURED``, from
``python -m vecu.tools.bench.accuracy``; the same plant run seen by one ECU per mode, as the bench
does). A change that makes any mode worse by more than 30 % on any figure fails here; an
improvement must lower ``MEASURED``: a figure that beats it by half fails too, saying so (its
1.3 x limit would let it get 2.6 times worse unseen).
"""

from __future__ import annotations

import math

import pytest

from vecu.tools.bench.multimode import run_modes

MODES = ("paper", "extended", "ekf")
MARGIN = 1.3
STALE = 0.5  # a figure below STALE x its MEASURED: MEASURED is out of date
KEYS = (
    "vx_max_abs_err",
    "vy_max_abs_err",
    "yaw_max_abs_err_deg",
    "fx_rel_rms_err",
    "fx_max_abs_err_N",
    "fy_rel_rms_err",
    "fz_max_abs_err_daN",
    "torque_rms_err",
)
# scenario -> mode -> metric -> measured (vehicle 2, realistic, seed 0)
MEASURED: dict[str, dict[str, dict[str, float]]] = {
    "paper_braking_in_turn": {
        "paper": dict(vx_max_abs_err=0.0275, vy_max_abs_err=0.0218, yaw_max_abs_err_deg=0.515,
                      fx_rel_rms_err=0.2245, fy_rel_rms_err=0.0399, fz_max_abs_err_daN=22.71,
                      torque_rms_err=35.15),
        "extended": dict(vx_max_abs_err=0.0262, vy_max_abs_err=0.0309, yaw_max_abs_err_deg=0.433,
                         fx_rel_rms_err=0.0763, fy_rel_rms_err=0.042, fz_max_abs_err_daN=13.25,
                         torque_rms_err=19.61),
        "ekf": dict(vx_max_abs_err=0.0219, vy_max_abs_err=0.0228, yaw_max_abs_err_deg=0.0877,
                    fx_rel_rms_err=0.0480, fy_rel_rms_err=0.0322, fz_max_abs_err_daN=4.07,
                    torque_rms_err=12.17),
    },
    "double_lane_change": {
        "paper": dict(vx_max_abs_err=0.0157, vy_max_abs_err=0.0249, yaw_max_abs_err_deg=0.193,
                      fy_rel_rms_err=0.0499, fz_max_abs_err_daN=29.53, torque_rms_err=27.42),
        "extended": dict(vx_max_abs_err=0.012, vy_max_abs_err=0.0183, yaw_max_abs_err_deg=0.181,
                         fy_rel_rms_err=0.0658, fz_max_abs_err_daN=30.95, torque_rms_err=15.76),
        "ekf": dict(vx_max_abs_err=0.0183, vy_max_abs_err=0.0291, yaw_max_abs_err_deg=0.0756,
                    fy_rel_rms_err=0.0401, fz_max_abs_err_daN=7.11, torque_rms_err=7.82),
    },
}  # fmt: skip


def _judge(label: str, metrics: dict, measured: dict[str, float]) -> None:
    """Every figure within MARGIN x its MEASURED, and none below STALE x it."""
    stale = []
    for key, ref in measured.items():
        got = metrics.get(key)
        assert got is not None and math.isfinite(got), f"{label}: {key} missing"
        assert got <= MARGIN * ref, f"{label}: {key} {got:.4g} > 1.3 x {ref:.4g}"
        if got < STALE * ref:
            stale.append(f"{key} {got:.4g} (MEASURED {ref:.4g})")
    assert not stale, (
        f"{label}: better by more than half than MEASURED, which must be lowered to the new "
        f"figures (python -m vecu.tools.bench.accuracy): {', '.join(stale)}"
    )


@pytest.fixture(scope="module", params=sorted(MEASURED))
def scored(request):
    return request.param, run_modes(request.param, 2, "realistic", 0, MODES)


@pytest.mark.parametrize("mode", MODES)
def test_no_mode_gets_worse(scored, mode):
    scenario, res = scored
    m = res[mode]["metrics"]
    assert m["valid_fraction"] > 0.97
    _judge(f"{scenario} {mode}", m, MEASURED[scenario][mode])


def test_the_ekf_mode_beats_the_paper_mode_where_the_paper_is_weak(scored):
    """The point of the ekf mode: torque, forces and yaw angle better than the paper's own."""
    scenario, res = scored
    ekf, paper = res["ekf"]["metrics"], res["paper"]["metrics"]
    for key in ("yaw_max_abs_err_deg", "fz_max_abs_err_daN", "torque_rms_err"):
        assert ekf[key] < paper[key], f"{scenario}: {key} ekf {ekf[key]:.4g} >= {paper[key]:.4g}"


# the ekf mode where its load model and lateral forces are tried hardest: a sine with dwell on
# CommonRoad vehicle 1 (peak ay 9 m/s^2, past the training's 7.4; the heave after the steering
# reversal, the lateral forces sent for their instant)
SINE_V1_EKF = {
    "vx_max_abs_err": 0.0452, "vy_max_abs_err": 0.0499, "yaw_max_abs_err_deg": 0.115,
    "fy_rel_rms_err": 0.0363, "fz_max_abs_err_daN": 23.87, "torque_rms_err": 9.81,
}  # fmt: skip


def test_the_ekf_mode_on_a_sine_with_dwell_on_another_car():
    m = run_modes("sine_with_dwell", 1, "realistic", 0, ("ekf",))["ekf"]["metrics"]
    assert m["valid_fraction"] > 0.95
    _judge("sine_with_dwell v1 ekf", m, SINE_V1_EKF)


def test_a_figure_better_by_half_fails_asking_for_new_measured():
    ref = {"vx_max_abs_err": 0.02, "torque_rms_err": 10.0}
    _judge("same", {"vx_max_abs_err": 0.021, "torque_rms_err": 10.0}, ref)
    with pytest.raises(AssertionError, match=r"must be lowered.*torque_rms_err 4\.9 "):
        _judge("better", {"vx_max_abs_err": 0.02, "torque_rms_err": 4.9}, ref)
    with pytest.raises(AssertionError, match=r"vx_max_abs_err 0\.03 > 1\.3 x"):
        _judge("worse", {"vx_max_abs_err": 0.03, "torque_rms_err": 10.0}, ref)
