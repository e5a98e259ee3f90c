"""Adapter for the CommonRoad multi-body model (``vehiclemodels.vehicle_dynamics_mb``): "mb_cr".

The package's model (Althoff & Würsching, "CommonRoad: Vehicle Models", 2020): 29 states
(sprung mass 6 DOF, two unsprung axles, four wheel spins, two compliant joints), Magic Formula
tires with combined slip, parameter sets 1-3 (``vehiclemodels.parameters_vehicle1..3``; set 4 is
the semi-trailer truck, which has no multi-body parameters). It plays the role Callas plays in
the paper. The plant's default ``"mb"`` is the same model compiled (``plant.models.mb_compiled``,
the package's equations restated as numba kernels); this adapter, ``"mb_cr"``, runs the package
itself and is the reference the compiled one is tested against.

Inputs. The package takes (steering velocity of the front wheels [rad/s], longitudinal
acceleration [m/s^2]); the acceleration enters only as wheel torques,
``T_B or T_E = m R_w a`` split by the fixed ratios ``T_sb``/``T_se``. Departure: we pass
acceleration 0 (no package torque) and add each wheel's own resultant torque ``T_k / I_y_w`` to
its spin equation, the same model with a per-wheel torque input, so that the actuators' brake
balance, driven axle and rolling resistance are what the wheels really get (and what the truth
reports). The road-wheel angle command becomes a steering velocity ``(delta_cmd - delta)/dt``
held over the step (reaches the command in one step within the package's rate limit).

Integration. Classical RK4 at a fixed step, inputs held. Default ``DT = 1 ms``: the stiffest
mode is the wheel spin on the tire's slip stiffness, ``lambda ~ -R^2 Kx / (Iw v)``
(``Kx = p_kx1 Fz ~ 6e4 N``) ~ -4200/v [1/s]; RK4 is stable for ``|lambda dt| < 2.78``, i.e. down
to v ~ 1.5 m/s at 1 ms (scenarios end above 3 m/s). 1 ms is also the observer's base step.
Measured on the paper's scenario against 0.5 ms: 1 ms differs by < 1 mm/s in Vx and < 2 N in
Fx; 2 ms by < 6 N; 4 ms goes unstable below ~6 m/s (Fx error 1.4 kN), as predicted.
The derivative at the end of a step is kept: its input-free part gives the truth's kinematic
accelerations and is reused as the first RK4 stage of the next step (4 package calls per step).

Frame. The package works in SAE (x forward, y right, z down; yaw, steering and lateral
quantities positive to the right; pitch positive nose up). ``_to_iso`` is the ONE place that
converts to ISO 8855 (y left, z up, positive left; pitch positive nose down): y, yaw, yaw rate,
steering, lateral force and lateral acceleration change sign; x, roll (about the common x axis),
wheel spin and the vertical load do not. MB's ``Vy`` is the sprung mass's lateral speed.

Range. Below ``MIN_SPEED`` (the package switches to a kinematic model at 0.1 m/s and has no
standstill) and when a wheel-frame speed reaches zero (a spin: the package divides by it),
``step`` raises ``ModelRangeError`` with one sentence. Known package trait: its lateral Magic
Formula uses ``sign(camber)``, so Fy has small steps when a wheel's camber crosses zero.
"""

from __future__ import annotations

import functools
import importlib
import math

import numpy as np
from vehiclemodels.init_mb import init_mb
from vehiclemodels.utils.steering_constraints import steering_constraints
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

from vecu.common.errors import ConfigError
from vecu.plant import truth as T
from vecu.plant.models.base import Command, ModelRangeError, resultant_torque
from vecu.plant.models.mb_tires import tire_forces
from vecu.plant.variation import Variation

DT = 1e-3  # [s] default fixed step (see the module docstring)
SETTLE_TIME = 3.0  # [s] suspension settling before t = 0 (see ``MultibodyModel._settle``)
_SETTLED: dict[tuple, tuple[list[float], np.ndarray]] = {}  # settled states, their torques
MAX_SETTLED = 64  # kept at most (oldest dropped)
MIN_SPEED = 1.0  # [m/s] below it the package heads for its kinematic switch: a ModelRangeError
MB_SETS = (1, 2, 3)
N_MB = 29
# MB state slots (0-based) used at the boundary
X_POS, Y_POS, DELTA_F, VX, YAW, YAW_RATE, ROLL, PITCH, VY = 0, 1, 2, 3, 4, 5, 6, 8, 10
OMEGA = 23  # 4 wheel speeds LF RF LR RR
_NO_INPUT = (0.0, 0.0)


@functools.cache
def mb_parameters(vehicle: int):
    """The package's parameter object for CommonRoad vehicle ``vehicle`` (1, 2 or 3)."""
    if vehicle not in MB_SETS:
        raise ConfigError(
            f"vehicle parameter set {vehicle!r} has no multi-body parameters; "
            f"use one of {', '.join(map(str, MB_SETS))}"
        )
    mod = importlib.import_module(f"vehiclemodels.parameters_vehicle{vehicle}")
    return getattr(mod, f"parameters_vehicle{vehicle}")()


def set_vehicle(model, vehicle: int, rolling_resistance: float, variation: Variation | None):
    """What both multi-body models (the package's path and the compiled one) keep of their
    car: the package's parameter object ``p`` (the variation applied), ``truth`` and the
    figures the plant reads (mass, radius, wheel inertia, wheelbase)."""
    model.variation = variation or Variation()
    model.p = model.variation.apply_mb(mb_parameters(vehicle))
    model.vehicle = vehicle
    model.f_rr = float(rolling_resistance)  # [-] rolling-resistance coefficient
    model.truth = T.new_truth()
    model.mass = float(model.p.m)  # [kg]
    model.radius = float(model.p.R_w)  # [m] effective wheel radius
    model.wheel_inertia = float(model.p.I_y_w)  # [kg m^2]
    model.wheelbase = float(model.p.a + model.p.b)  # [m]


class MultibodyModel:
    """CommonRoad MB behind ``plant.models.base.VehicleModel`` (ISO truth, per-wheel torques)."""

    name = "mb_cr"  # make_model's name: the package path, the reference

    def __init__(
        self, vehicle: int = 2, rolling_resistance: float = 0.0, variation: Variation | None = None
    ) -> None:
        set_vehicle(self, vehicle, rolling_resistance, variation)
        self.x: list[float] = [0.0] * N_MB  # MB state (SAE), a list: the package indexes it
        self._f0: list[float] = [0.0] * N_MB  # input-free derivative at x
        self._torque = np.zeros(4)  # [N m] resultant wheel torques of the current step
        self._fx = np.zeros(4)
        self._fy = np.zeros(4)
        self._fz = np.zeros(4)

    # -- VehicleModel --------------------------------------------------------------------
    def reset(self, vx0: float, yaw0: float = 0.0) -> None:
        # init_mb: [sx, sy, delta, v, psi, psi_dot, beta] in SAE (yaw positive right).
        self.x = [float(v) for v in init_mb([0.0, 0.0, 0.0, vx0, -yaw0, 0.0, 0.0], self.p)]
        self._torque[:] = 0.0
        self._f0 = vehicle_dynamics_mb(self.x, _NO_INPUT, self.p)
        self._settle(vx0, yaw0)
        self._to_iso(0.0)

    def _settle(self, vx0: float, yaw0: float) -> None:
        """Let the suspension find its equilibrium, then restore the initial motion.

        ``init_mb`` is only close to the static equilibrium (a 5 % load bounce at 1.1 Hz, lightly
        damped, follows); we roll for ``SETTLE_TIME`` with no drive or brake torque, then put
        back position, heading and speed (wheel speeds scaled with it) so that every scenario
        starts from a settled car. Settled states are cached per (vehicle, speed, f_rr,
        variation).
        """
        key = (self.vehicle, float(vx0), self.f_rr, self.variation.key())
        if key not in _SETTLED:  # deterministic, so one settling per process and start
            cmd = Command()
            for _ in range(round(SETTLE_TIME / DT)):
                self.step(DT, cmd)
            if len(_SETTLED) >= MAX_SETTLED:  # a campaign's worker sees many varied cars
                _SETTLED.pop(next(iter(_SETTLED)))
            _SETTLED[key] = (list(self.x), self._torque.copy())
        settled, torque = _SETTLED[key]
        x = self.x = list(settled)
        self._torque[:] = torque  # the truth at t = 0 the same whether settled now or cached
        scale = vx0 / x[VX] if x[VX] > 0.0 else 1.0
        x[X_POS], x[Y_POS], x[YAW] = 0.0, 0.0, -yaw0
        x[VX] = vx0
        for k in range(4):
            x[OMEGA + k] *= scale
        self._f0 = vehicle_dynamics_mb(x, _NO_INPUT, self.p)

    def step(self, dt: float, cmd: Command) -> None:
        p = self.p
        resultant_torque(cmd.drive, cmd.brake, self._fz, self.radius, self.f_rr, self._torque)
        tq = self._torque.tolist()
        # MB has one steering angle for both front wheels and no rear steering.
        delta_sae = -0.5 * (cmd.delta[0] + cmd.delta[1])
        v_steer = (delta_sae - self.x[DELTA_F]) / dt
        x0 = self.x
        h2, h6 = 0.5 * dt, dt / 6.0
        try:
            k1 = self._with_inputs(x0, self._f0, v_steer, tq)
            k2 = self._rhs([a + h2 * b for a, b in zip(x0, k1, strict=True)], v_steer, tq)
            k3 = self._rhs([a + h2 * b for a, b in zip(x0, k2, strict=True)], v_steer, tq)
            k4 = self._rhs([a + dt * b for a, b in zip(x0, k3, strict=True)], v_steer, tq)
            x1 = [
                a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                for a, b1, b2, b3, b4 in zip(x0, k1, k2, k3, k4, strict=True)
            ]
            self._f0 = vehicle_dynamics_mb(x1, _NO_INPUT, p)  # also clamps negative wheel spin
        except (ZeroDivisionError, ValueError, OverflowError) as exc:
            # The package divides by the wheel-frame speed: a spin or a stop ends its range.
            raise ModelRangeError(
                f"the multi-body model cannot continue (vx = {x0[VX]:.2f} m/s): a wheel stopped "
                f"or rolled backwards, i.e. the car spun or stopped ({exc})"
            ) from None
        self.x = x1
        if x1[VX] < MIN_SPEED:
            raise ModelRangeError(
                f"the multi-body model cannot simulate standstill (vx = {x1[VX]:.2f} m/s is below "
                f"{MIN_SPEED} m/s); end the scenario at a higher speed"
            )
        self._to_iso(cmd.swa)

    # -- internals -----------------------------------------------------------------------
    def _rhs(self, x: list[float], v_steer: float, tq: list[float]) -> list[float]:
        return self._with_inputs(x, vehicle_dynamics_mb(x, _NO_INPUT, self.p), v_steer, tq)

    def _with_inputs(
        self, x: list[float], f: list[float], v_steer: float, tq: list[float]
    ) -> list[float]:
        """Add the inputs to the input-free derivative ``f`` (in place) and return it."""
        f[DELTA_F] = steering_constraints(x[DELTA_F], v_steer, self.p.steering)
        inv_iw = 1.0 / self.wheel_inertia
        for k in range(4):
            d = f[OMEGA + k] + tq[k] * inv_iw
            if x[OMEGA + k] <= 0.0 and d < 0.0:  # negative wheel spin forbidden (package rule)
                d = 0.0
            f[OMEGA + k] = d
        return f

    def _to_iso(self, swa: float) -> None:
        """The SAE -> ISO 8855 boundary: fill ``truth`` from the MB state (the only place)."""
        x, f0, tr = self.x, self._f0, self.truth
        tire_forces(x, self.p, self._fx, self._fy, self._fz)
        vx, vy_sae, r_sae = x[VX], x[VY], x[YAW_RATE]
        tr[T.VX] = vx
        tr[T.VY] = -vy_sae
        tr[T.YAW_RATE] = -r_sae
        tr[T.YAW] = -x[YAW]
        tr[T.SIDESLIP] = math.atan2(-vy_sae, vx)
        # Kinematic accelerations; the frame change flips Vy and r together, so ax keeps its form.
        tr[T.AX] = f0[VX] - r_sae * vy_sae
        tr[T.AY] = -(f0[VY] + r_sae * vx)
        tr[T.ROLL] = x[ROLL]  # rotation about x: same sign in both frames (right side down)
        tr[T.PITCH] = -x[PITCH]  # SAE nose up -> ISO nose down
        tr[T.POS_X] = x[X_POS]
        tr[T.POS_Y] = -x[Y_POS]
        tr[T.SWA] = swa
        for k in range(4):
            tr[T.OMEGA + k] = x[OMEGA + k]
            tr[T.DELTA + k] = -x[DELTA_F] if k < 2 else 0.0
            tr[T.FX + k] = self._fx[k]
            tr[T.FY + k] = -self._fy[k]
            tr[T.FZ + k] = self._fz[k]
            tr[T.TORQUE + k] = self._torque[k]
