"""The extended mode's longitudinal channel: slips from w^, own relaxation, ax force balance.

Its claims (the wheel-speed ripple filtered, an accelerometer offset estimated) on the
CommonRoad multi-body plant (``tools.rig.embedded``, the paper's braking in turn), not the
observer's own model; its parameters and equations on the BO oracle (``conftest``). In both,
the extended load model is set to eq. 16's so that only the longitudinal additions differ
from the paper mode. Bounds: the figures measured when they were set (given beside each) with
a margin; the runs are deterministic (lockstep, seed 0).
"""

from __future__ import annotations

import numpy as np

from vecu.ecu.observer import MODE_EXTENDED, MODE_PAPER, load_params, new_input, new_state
from vecu.ecu.observer import params as P
from vecu.ecu.observer import slots as S
from vecu.ecu.observer.model import tilt_compensated, tilt_compensated_lagged
from vecu.tools.cli.plantopts import sensor_config
from vecu.tools.rig.embedded import EmbeddedRun

CYCLE = 0.01  # [s] one ECU cycle on the plant


def _eq16_loads(p: np.ndarray) -> np.ndarray:
    p = p.copy()
    p[P.P_LOAD_TAU] = 0.0
    p[P.P_ROLL_SHARE_F] = p[P.P_LR] / (p[P.P_LF] + p[P.P_LR])
    p[P.P_EXT_H] = p[P.P_H]
    p[P.P_ROLL_GRAD] = p[P.P_PITCH_GRAD] = 0.0
    return p


def _on_plant(mode: int, sensors, params=_eq16_loads, duration: float | None = None) -> dict:
    """The paper's braking in turn on the multi-body plant: per cycle the Fx and Vx errors of
    the sent estimates against the truth, and the observer's ax offset estimate b_ax."""
    run = EmbeddedRun("paper_braking_in_turn", mode=mode, sensors=sensors, truth=False,
                      duration=duration)  # fmt: skip
    run.ecu.p[:] = params(run.ecu.p)
    bax, inner = [], run.cycle

    def cycle(k: int, t_ns: int) -> None:
        inner(k, t_ns)
        bax.append(run.ecu.x[S.BAX])

    run.cycle = cycle
    res = run.run()
    n = res.est["vx"].size
    fx = np.array([res.est[f"fx_{w}"] - res.truth[f"fx_{w}"] for w in S.WHEELS])
    return {"t": np.arange(n) * CYCLE, "fx": fx, "vx": res.est["vx"] - res.truth["vx"],
            "bax": np.array(bax[:n])}  # fmt: skip


def test_shipped_and_default_parameters():
    v = load_params("cr_vehicle2")
    assert v.ext_sigma_x == (1.0,) * 4 and v.ext_gain_fx == 100.0
    assert v.ax_offset_tau == 1.0 and v.ext_gain_vx == 0.5
    p = v.to_array()
    assert np.all(p[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] == 1.0)
    assert p[P.P_EXT_K_FX] == 100.0 and p[P.P_EXT_AX_TAU] == 1.0 and p[P.P_EXT_K_VX] == 0.5
    # Not set: the paper's relaxation lengths, no force balance, no offset, no blend.
    q = load_params("peugeot406")
    assert q.ext_sigma_x == q.sigma_x and q.ext_gain_fx == 0.0
    assert q.ax_offset_tau == 0.0 and q.ext_gain_vx == 0.0
    # Slots are only appended (numba caches of other modules hold the old numbers).
    assert (P.P_EXT_K_FX, P.P_EXT_SIGX, P.P_EXT_AX_TAU, P.P_EXT_K_VX, P.N_P) == (64, 65, 69, 70, 71)


def test_lagged_tilt_compensation_settles_to_the_quasi_static_one(p_cr2):
    x, u = new_state(), new_input()
    u[S.AX], u[S.AY] = -5.0, 4.0
    ax_q, ay_q = tilt_compensated(u, p_cr2)
    x[S.AXF], x[S.AYF] = ax_q, ay_q  # settled: the lag's state holds the kinematic values
    ax_l, ay_l = tilt_compensated_lagged(x, 0, u, p_cr2)
    assert abs(ax_l - ax_q) < 1e-12 and abs(ay_l - ay_q) < 1e-12
    # Just after a step the body has not pitched yet: the reading is taken as it is.
    x[S.AXF] = x[S.AYF] = 0.0
    assert tilt_compensated_lagged(x, 0, u, p_cr2) == (-5.0, 4.0)


def test_paper_mode_ignores_the_extended_parameters(bo, p_cr2, run_obs):
    q = p_cr2.copy()
    q[P.P_EXT_SIGX : P.P_EXT_SIGX + 4] = 3.0
    q[P.P_EXT_K_FX] = 500.0
    q[P.P_EXT_AX_TAU] = 0.1
    a = run_obs(bo, p_cr2, MODE_PAPER, vx_err=1.0)
    b = run_obs(bo, q, MODE_PAPER, vx_err=1.0)
    np.testing.assert_array_equal(a["x"], b["x"])
    np.testing.assert_array_equal(a["y"], b["y"])


def test_wheel_speed_ripple_is_filtered():
    """The realistic sensors' ABS ripple (toothed wheels, frame-held): the extended mode's F^x
    error is less than half the paper mode's (measured: 53 against 131 N RMS, 0.40; on ideal
    sensors 49 against 52 N: the gain is the ripple's, not a better model's)."""
    rms = {}
    for mode in (MODE_PAPER, MODE_EXTENDED):
        run = _on_plant(mode, "realistic")
        err = run["fx"][:, run["t"] >= 1.0]
        assert np.all(np.isfinite(err))
        rms[mode] = float(np.sqrt(np.mean(err**2)))
    assert rms[MODE_EXTENDED] < 0.5 * rms[MODE_PAPER], rms


def _ax_offset_sensors(tmp_path, size: float):
    """Ideal sensors with a constant accelerometer offset of ``size`` [m/s^2] from the start."""
    f = tmp_path / "ax_offset.toml"
    f.write_text(f'base = "ideal"\n[[fault]]\nkind = "ax_offset"\nsize = {size}\nonset = 0.0\n')
    return sensor_config(str(f))


def test_accelerometer_offset_is_estimated(tmp_path):
    """A constant 0.2 m/s^2 accelerometer offset ends in b_ax, not in Vx^ or F^x."""
    steady = slice(round(3.0 / CYCLE), round(4.0 / CYCLE))  # 3 tau_b in, before the braking
    clean = _on_plant(MODE_EXTENDED, "ideal", duration=4.0)
    biased = _on_plant(MODE_EXTENDED, _ax_offset_sensors(tmp_path, 0.2), duration=4.0)
    # b_ax is the plant's own (0.000-0.002 m/s^2) plus the offset (measured 0.194-0.204)
    assert np.abs(biased["bax"][steady] - clean["bax"][steady] - 0.2).max() < 0.02
    assert np.abs(biased["vx"][steady]).max() < 0.01  # [m/s] (measured 0.0059; clean 0.0042)

    def rms(run: dict) -> float:
        return float(np.sqrt(np.mean(run["fx"][:, steady] ** 2)))

    # [N] measured 29.8 against 26.6 clean; without the offset estimate 50.9 (0.2 M ~ 220 N
    # of bias taken up by the slips)
    assert rms(biased) < rms(clean) + 10.0

    # Without the offset estimate the bias balances against the slips: a Vx^ offset of about
    # (sigma k_fx / v) M b v / (4 C_s) (measured 0.17 m/s on this plant)
    def no_offset_estimate(p: np.ndarray) -> np.ndarray:
        p = _eq16_loads(p)
        p[P.P_EXT_AX_TAU] = 0.0
        return p

    uncorrected = _on_plant(MODE_EXTENDED, _ax_offset_sensors(tmp_path, 0.2), no_offset_estimate,
                            duration=4.0)  # fmt: skip
    assert np.abs(uncorrected["vx"][steady]).min() > 0.08
    assert rms(uncorrected) > rms(clean) + 15.0
