"""Physics consistency of a replay's estimates, from the log itself (no truth needed).

A foreign car's log has no ground truth, so whether the estimates can be believed is shown by
the laws they must obey, on the cycles whose estimates were sent VALID (per estimate group):

    sum_fx_rms_g      RMS of (sum Fx - M ax) / (M g)        [-]  ax: the accelerometer less
                                                                 the gravity of the pitch the
                                                                 vehicle file states
    sum_fy_rms_g      RMS of (sum Fy - M ay) / (M g)        [-]  ay the same, roll
    sum_fz_mean       mean of sum Fz / (M g) - 1            [-]  the loads carry the car
    torque_sign_share share of the cycles with |ax| > AX_SIGN where the sign of the sum of the
                      torques is the sign of the motion's need (drive or brake)   [-]
    radius_ratio      mean wheel speed (w R of the vehicle file) over the log's own speed
                      signal (a mapping's reference named like SPEED_REFERENCES), minus 1,
                      where that is above V_REF and |ax| < AX_SIGN: the file's radii, for
                      angular wheel speeds (a mapping's linear ones, km/h, are turned into
                      rad/s with those radii, so the ratio then checks the car's wheel
                      speeds against its own speed signal)                        [-]
    yaw_rate_rms      RMS of the yaw rate estimate minus the rear wheels' (v_RR - v_RL) /
                      (2 E_r), low-passed over YAW_TAU, above V_MIN, |ax| < AX_SIGN [rad/s]
Each figure has a limit (``LIMITS``); ``fails`` lists those beyond, with what the figure
suggests. M, g, the radii and the track come from the vehicle file the replay ran. What these
cannot show: the mass itself. Every estimator here builds its loads from the file's M (so sum Fz
/ M g checks the load model, not the mass), and the ekf mode fuses M ax into its forces; a mass
30 % off is not observable from wheel speeds and an IMU (``vecu identify --drive`` says so).

``Consistency`` accumulates block by block (the replay's output blocks), so memory does not
grow with the log: these are the whole log's figures, after the fact (a replay's and ``vecu
run``'s, ``of_run``). The ECU judges the same sums live, over 1 s, and sends the estimates
DEGRADED beyond the same limits (``ecu.runtime.consistency``, EST_QUALITY.SUM_F*_FAULT).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_KS_PITCH_GRAD, P_KS_ROLL_GRAD
from vecu.ecu.runtime.consistency import LIMIT_XY, LIMIT_Z

AX_SIGN = 1.0  # [m/s^2] |ax| beyond which the torques' sign is judged
V_MIN = 3.0  # [m/s] the wheels' yaw rate below is too coarse
YAW_TAU = 0.3  # [s] low-pass of the yaw-rate difference
CYCLE_S = 0.01  # [s] the ECU's cycle
# figure -> (limit, comparison, what a failure suggests)
LIMITS: dict[str, tuple[float, str, str]] = {
    "sum_fx_rms_g": (LIMIT_XY, "<=", "the tire or brake model does not fit (or the mass)"),
    "sum_fy_rms_g": (LIMIT_XY, "<=", "the cornering model or the roll's gravity does not fit"),
    "sum_fz_mean": (LIMIT_Z, "abs<=", "the mass of the vehicle file is not the car's"),
    "torque_sign_share": (0.9, ">=", "torques against the motion: a sign or the brake split"),
    "yaw_rate_rms": (0.02, "<=", "the gyro or the rear track does not fit the wheels"),
    "radius_ratio": (0.03, "abs<=", "the rolling radii do not fit the car's speed (tire size)"),
}
SPEED_REFERENCES = ("speed", "vehicle_speed", "vx", "v")  # reference names read as its speed
V_REF = 5.0  # [m/s] the speed reference below is not compared
WHEELS = ("FL", "FR", "RL", "RR")
# raw input columns the replay records per cycle
INPUTS = ("ws_FL", "ws_FR", "ws_RL", "ws_RR", "ax", "ay", "yaw_rate")


class Consistency:
    """Sums over the VALID cycles of the figures of the module docstring."""

    def __init__(
        self, params: VehicleParams, est_keys: Sequence[str], ref_names: Sequence[str] = ()
    ) -> None:
        self.m = params.mass
        self.g = params.gravity
        self.radii = np.asarray(params.rolling_radius, float)
        self.half_rear = params.half_track_rear
        p = params.to_array()
        # the tilt's gravity in the accelerometers, where the vehicle file says they read it
        grav = p[P_K_GRAV] if params.has_estimator else 0.0
        self.k_roll = p[P_KS_ROLL_GRAD] * grav
        self.k_pitch = p[P_KS_PITCH_GRAD] * grav
        self.col = {k: i for i, k in enumerate(est_keys)}
        self._sq = dict.fromkeys(("fx", "fy", "r"), 0.0)
        self._n = dict.fromkeys(("fx", "fy", "fz", "r", "sign"), 0)
        self._fz = 0.0
        self._sign_ok = 0
        self._d = math.nan  # the low-passed yaw-rate difference, carried across blocks
        names = [n.lower() for n in ref_names]
        self._i_ref = next((names.index(n) for n in SPEED_REFERENCES if n in names), None)
        self._v_sum = self._ref_sum = 0.0
        self._n["ref"] = 0

    def _cols(self, quantity: str) -> list[int]:
        return [self.col[f"{quantity}_{w}"] for w in WHEELS]

    def _valid(self, quality: np.ndarray, cols: list[int]) -> np.ndarray:
        return (quality[:, cols] == 0).all(axis=1)

    def add(self, est: np.ndarray, quality: np.ndarray, inputs: np.ndarray, refs=None) -> None:
        """One block: ``est`` (n, len(est_keys)) as sent, ``quality`` the same shape (0 VALID),
        ``inputs`` (n, len(INPUTS)) as decoded, SI; ``refs`` (n, len(ref_names)), SI."""
        mg = self.m * self.g
        ws, ax_m, ay_m, _r_m = inputs[:, :4], inputs[:, 4], inputs[:, 5], inputs[:, 6]
        ax = ax_m / (1.0 + self.g * self.k_pitch)  # the accelerometers' tilt's gravity off
        ay = ay_m / (1.0 + self.g * self.k_roll)
        for quantity, acc in (("fx", ax), ("fy", ay)):
            cols = self._cols(quantity)
            ok = self._valid(quality, cols) & np.isfinite(acc)
            res = (np.nansum(est[ok][:, cols], axis=1) - self.m * acc[ok]) / mg
            self._sq[quantity] += float(np.sum(res * res))
            self._n[quantity] += int(ok.sum())
        cols = self._cols("fz")
        ok = self._valid(quality, cols)
        self._fz += float(np.sum(np.nansum(est[ok][:, cols], axis=1) / mg - 1.0))
        self._n["fz"] += int(ok.sum())
        cols = self._cols("torque")
        ok = self._valid(quality, cols) & (np.abs(ax) > AX_SIGN)
        total = np.nansum(est[ok][:, cols], axis=1)
        self._sign_ok += int(np.sum(np.sign(total) == np.sign(ax[ok])))
        self._n["sign"] += int(ok.sum())
        v = ws * self.radii
        r_w = (v[:, 3] - v[:, 2]) / (2.0 * self.half_rear)
        ir = self.col["yaw_rate"]
        d = self._smoothed(est[:, ir] - r_w)
        quiet = np.abs(ax) < AX_SIGN  # braking or driving, the wheels' slips differ left/right
        ok = (quality[:, ir] == 0) & (v.mean(axis=1) > V_MIN) & quiet & np.isfinite(d)
        self._sq["r"] += float(np.sum(d[ok] ** 2))
        self._n["r"] += int(ok.sum())
        if self._i_ref is not None and refs is not None:
            ref = refs[:, self._i_ref]
            ok = np.isfinite(ref) & (ref > V_REF) & quiet & np.isfinite(v).all(axis=1)
            self._v_sum += float(v[ok].mean(axis=1).sum())
            self._ref_sum += float(ref[ok].sum())
            self._n["ref"] += int(ok.sum())

    def _smoothed(self, d: np.ndarray) -> np.ndarray:
        """``d`` low-passed over YAW_TAU, carried across blocks (a NaN restarts it): the
        wheels' yaw rate holds ~0.03 rad/s of ABS ripple a sample."""
        out = np.empty_like(d)
        a, state = CYCLE_S / YAW_TAU, self._d
        for i, value in enumerate(d.tolist()):
            state = value if not math.isfinite(state) else state + a * (value - state)
            out[i] = state
        self._d = state
        return out

    def figures(self) -> dict[str, float | None]:
        def rms(key: str) -> float | None:
            n = self._n[key]
            return math.sqrt(self._sq[key] / n) if n else None

        n_fz, n_sign = self._n["fz"], self._n["sign"]
        return {
            "sum_fx_rms_g": rms("fx"),
            "sum_fy_rms_g": rms("fy"),
            "sum_fz_mean": self._fz / n_fz if n_fz else None,
            "torque_sign_share": self._sign_ok / n_sign if n_sign else None,
            "yaw_rate_rms": rms("r"),
            "radius_ratio": self._v_sum / self._ref_sum - 1.0 if self._n["ref"] else None,
        }

    def result(self) -> dict:
        """{"figures", "cycles" (per figure), "limits", "fails" [sentences]}."""
        fig = self.figures()
        fails = []
        for key, (limit, how, why) in LIMITS.items():
            value = fig[key]
            if value is None:
                continue
            bad = {"<=": value > limit, ">=": value < limit, "abs<=": abs(value) > limit}[how]
            if bad:
                fails.append(f"{key} {value:.3g} (limit {limit:g}): {why}")
        cycles = {
            "sum_fx_rms_g": self._n["fx"], "sum_fy_rms_g": self._n["fy"],
            "sum_fz_mean": self._n["fz"], "torque_sign_share": self._n["sign"],
            "yaw_rate_rms": self._n["r"], "radius_ratio": self._n["ref"],
        }  # fmt: skip
        return {"figures": fig, "cycles": cycles, "limits": {k: v[0] for k, v in LIMITS.items()},
                "fails": fails}  # fmt: skip


def of_run(params: VehicleParams, res) -> dict:
    """``Consistency.result()`` of a ``vecu run`` (``tools.rig.embedded.RunResult``): its
    estimates and qualities as sent and the inputs the ECU decoded, the figures a replay of
    its log gives, from the run itself (no truth used)."""
    from vecu.ecu.runtime.iomap import QUALITY_ORDER
    from vecu.tools.replay.columns import QUALITY_OF

    keys = list(res.est)
    c = Consistency(params, keys)
    n = min(len(res.t), res.inputs.shape[0], res.quality.shape[0])
    if n:
        est = np.column_stack([res.est[k][:n] for k in keys])
        cols = [QUALITY_ORDER.index(QUALITY_OF[k]) for k in keys]
        c.add(est, res.quality[:n, cols], res.inputs[:n])
    return c.result()


def line(result: dict) -> str:
    """One line for the summary: every figure, or "-" where no VALID cycle had it."""
    f = result["figures"]

    def fmt(key: str, spec: str, scale: float = 1.0, unit: str = "") -> str:
        return "-" if f[key] is None else f"{f[key] * scale:{spec}}{unit}"

    verdict = "consistent" if not result["fails"] else f"{len(result['fails'])} beyond the limits"
    return (
        f"consistency: sum Fx - M ax {fmt('sum_fx_rms_g', '.3f')} g RMS, sum Fy - M ay "
        f"{fmt('sum_fy_rms_g', '.3f')} g RMS, sum Fz / M g {fmt('sum_fz_mean', '+.1f', 100, ' %')},"
        f" torque sign {fmt('torque_sign_share', '.0f', 100, ' %')}, yaw rate vs wheels "
        f"{fmt('yaw_rate_rms', '.4f')} rad/s RMS, wheels / speed signal "
        f"{fmt('radius_ratio', '+.1f', 100, ' %')}: {verdict}"
    )
