"""The CommonRoad multi-body model, compiled: the plant's default vehicle model (``"mb"``).

The same model as ``plant.models.multibody`` (the adapter around the ``vehiclemodels`` package,
kept as ``"mb_cr"``, the reference), with the package's right-hand side restated as numba
kernels in ``plant.models.mb_eqs`` and its parameters packed once into a flat vector
(``plant.models.mb_params``): the same 29 states in the package's SAE frame, the same
combined-slip Magic Formula tires, the same classical RK4 at ``DT`` = 1 ms with the inputs held
(4 right-hand sides per step, the end derivative reused as the next step's first stage). The
tests hold both paths to the same numbers (``tests/plant_models/test_mb_compiled.py``).

State ``x``: ``plant.models.mb_eqs`` (X_POS .. DY_R, SI, SAE). Inputs per step (``Command``):
    steering  the road-wheel angle command, mean of FL/FR [rad ISO] -> SAE ``delta_cmd``, applied
              as the steering velocity ``(delta_cmd - delta) / dt`` held over the step, limited by
              the package's ``steering_constraints`` (angle and rate limits: ``steering_rate``)
    torques   ``T_k = drive_k - brake_k - f_rr R Fz_k`` [N m] (``plant.models.base``; Fz of the
              last step's truth) added to each wheel's spin equation as ``T_k / I_y_w``; the
              package's own acceleration input is 0 (as the adapter: see its docstring)
    a wheel at zero spin may not be driven backwards (``dw/dt < 0`` at ``w <= 0`` is set to 0)
Feedback ``fb`` (kept between steps): FB_TORQUE 4 [N m] the step's torques, FB_FZ 4 [N] the
loads of the last truth.

Truth: ``_fill_truth`` is the ONE SAE -> ISO 8855 boundary (as ``MultibodyModel._to_iso``): y,
yaw, yaw rate, steering, lateral force and lateral acceleration change sign; x, roll, wheel
spin and the vertical load do not; pitch SAE nose up -> ISO nose down. The tire forces are the
model's own (``mb_eqs.tire_forces`` at the end state: what the package uses internally).

Range (one ``ModelRangeError`` sentence each, as the adapter's): a wheel-frame speed or a
slip-angle denominator at zero (where the package raises ``ZeroDivisionError``: a spin or a
stop) or a state that is not finite; ``vx`` below ``MIN_SPEED`` after a step (standstill).
One compiled call per plant step (``_plant_step``), allocation-free.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.models import mb_eqs as E
from vecu.plant.models import mb_params as P
from vecu.plant.models.base import Command, ModelRangeError, resultant_torque
from vecu.plant.models.multibody import DT, MAX_SETTLED, MIN_SPEED, SETTLE_TIME, set_vehicle
from vecu.plant.variation import Variation

# settled start states and their feedback (torques, loads) (this model's own cache)
_SETTLED: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

# feedback slots ``fb``
FB_TORQUE = 0  # [N m] 4 resultant wheel torques of the step
FB_FZ = 4  # [N] 4 vertical loads of the last truth
N_FB = 8
# work rows of ``_plant_step`` (each N_X long)
K1, K2, K3, K4, XS, X1, F1 = range(7)
N_WORK = 7
# step status
STEP_OK = 0
STEP_ZERO_SPEED = 1  # a wheel-frame speed or slip-angle denominator at zero: spin or stop
STEP_NOT_FINITE = 2  # the state or its derivative left the finite numbers
STEP_STANDSTILL = 3  # vx < MIN_SPEED
_REASONS = {
    STEP_ZERO_SPEED: "a wheel-frame speed reached zero",
    STEP_NOT_FINITE: "the state is no longer finite",
}


@kernel
def steering_rate(delta: float, v: float, p) -> float:
    """The package's ``steering_constraints``: 0 at an angle limit, else v rate-limited."""
    if (delta <= p[P.P_STEER_MIN] and v <= 0) or (delta >= p[P.P_STEER_MAX] and v >= 0):
        return 0.0
    if v <= p[P.P_STEER_V_MIN]:
        return p[P.P_STEER_V_MIN]
    if v >= p[P.P_STEER_V_MAX]:
        return p[P.P_STEER_V_MAX]
    return v


@kernel
def add_inputs(x, f, p, v_steer: float, torque) -> None:
    """Add the inputs to the input-free derivative ``f`` at ``x`` (in place)."""
    f[E.DELTA] = steering_rate(x[E.DELTA], v_steer, p)
    for k in range(4):
        d = f[E.OMEGA + k] + torque[k] * p[P.P_INV_I_Y_W]  # I_w dw/dt = -R Fx + T_k
        if x[E.OMEGA + k] <= 0.0 and d < 0.0:  # negative wheel spin forbidden
            d = 0.0
        f[E.OMEGA + k] = d


@kernel
def _stage(p, w, xs, f, v_steer: float, torque) -> bool:
    """One RK4 stage: ``f`` = dx/dt at ``xs`` with the inputs (``xs`` clamped in place)."""
    ok = E.deriv(xs, p, w, f)
    add_inputs(xs, f, p, v_steer, torque)
    return ok


@kernel
def rk4_step(x, f0, p, w, work, dt: float, v_steer: float, torque) -> int:
    """Classical RK4 of ``dt`` from ``x`` (``f0``: input-free dx/dt at ``x``) into
    ``work[X1]``, and the input-free dx/dt there into ``work[F1]``; a ``STEP_*`` status."""
    h2, h6 = 0.5 * dt, dt / 6.0
    k1, k2, k3, k4 = work[K1], work[K2], work[K3], work[K4]
    xs, x1, f1 = work[XS], work[X1], work[F1]
    n = x.shape[0]
    k1[:] = f0
    add_inputs(x, k1, p, v_steer, torque)
    for i in range(n):
        xs[i] = x[i] + h2 * k1[i]
    ok = _stage(p, w, xs, k2, v_steer, torque)
    for i in range(n):
        xs[i] = x[i] + h2 * k2[i]
    ok = _stage(p, w, xs, k3, v_steer, torque) and ok
    for i in range(n):
        xs[i] = x[i] + dt * k3[i]
    ok = _stage(p, w, xs, k4, v_steer, torque) and ok
    for i in range(n):
        x1[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    ok = E.deriv(x1, p, w, f1) and ok  # also clamps a negative wheel spin of the end state
    if not ok:
        return STEP_ZERO_SPEED
    for i in range(n):
        if not (math.isfinite(x1[i]) and math.isfinite(f1[i])):
            return STEP_NOT_FINITE
    return STEP_OK


@kernel
def _fill_truth(x, f0, w, fb, swa: float, truth) -> None:
    """The SAE -> ISO 8855 boundary: ``truth`` from state ``x``, its input-free derivative
    ``f0`` and the tire results ``w`` at ``x``; the loads kept in ``fb`` for the next torques."""
    vx, vy_sae, r_sae = x[E.VX], x[E.VY], x[E.YAW_RATE]
    truth[T.VX] = vx
    truth[T.VY] = -vy_sae
    truth[T.YAW_RATE] = -r_sae
    truth[T.YAW] = -x[E.YAW]
    truth[T.SIDESLIP] = math.atan2(-vy_sae, vx)
    # kinematic accelerations; the frame change flips Vy and r together, so ax keeps its form
    truth[T.AX] = f0[E.VX] - r_sae * vy_sae
    truth[T.AY] = -(f0[E.VY] + r_sae * vx)
    truth[T.ROLL] = x[E.ROLL]  # about the common x axis: the same sign in both frames
    truth[T.PITCH] = -x[E.PITCH]  # SAE nose up -> ISO nose down
    truth[T.POS_X] = x[E.X_POS]
    truth[T.POS_Y] = -x[E.Y_POS]
    truth[T.SWA] = swa
    for k in range(4):
        truth[T.OMEGA + k] = x[E.OMEGA + k]
        truth[T.DELTA + k] = -x[E.DELTA] if k < 2 else 0.0
        truth[T.FX + k] = w[E.W_FX + k]
        truth[T.FY + k] = -w[E.W_FY + k]
        truth[T.FZ + k] = w[E.W_FZ + k]
        truth[T.TORQUE + k] = fb[FB_TORQUE + k]
        fb[FB_FZ + k] = w[E.W_FZ + k]


@kernel
def _plant_step(x, f0, p, w, work, fb, drive, brake, delta, swa, dt, f_rr, truth) -> int:
    """One plant step in place (module docstring); ``x``, ``f0`` unchanged unless it ran."""
    torque = fb[FB_TORQUE : FB_TORQUE + 4]
    resultant_torque(drive, brake, fb[FB_FZ : FB_FZ + 4], p[P.P_R_W], f_rr, torque)
    # one steering angle for both front wheels (SAE), reached as a rate over the step
    v_steer = (-0.5 * (delta[0] + delta[1]) - x[E.DELTA]) / dt
    status = rk4_step(x, f0, p, w, work, dt, v_steer, torque)
    if status != STEP_OK:
        return status
    x[:] = work[X1]
    f0[:] = work[F1]
    if x[E.VX] < MIN_SPEED:
        return STEP_STANDSTILL
    for k in range(4):
        if x[E.OMEGA + k] == 0.0:  # clamped after the tires were evaluated: evaluate again
            E.tire_forces(x, p, w)
            break
    _fill_truth(x, f0, w, fb, swa, truth)
    return STEP_OK


def initial_state(vx0: float, yaw0: float, p, x: np.ndarray) -> None:
    """Straight-line start (as the package's ``init_mb`` with heading -yaw0 SAE, no yaw rate,
    no sideslip): unsprung heights at their static tire deflection, wheels rolling freely."""
    fz_f = p.m_s * P.G * p.b / (p.a + p.b) + p.m_uf * P.G  # static axle loads [N]
    fz_r = p.m_s * P.G * p.a / (p.a + p.b) + p.m_ur * P.G
    x[:] = 0.0
    x[E.VX] = vx0
    x[E.YAW] = -yaw0
    x[E.UNSPRUNG + E.U_Z] = fz_f / (2 * p.K_zt)
    x[E.UNSPRUNG + E.N_U + E.U_Z] = fz_r / (2 * p.K_zt)
    x[E.OMEGA : E.OMEGA + 4] = vx0 / p.R_w


class CompiledMultibodyModel:
    """CommonRoad MB compiled, behind ``plant.models.base.VehicleModel`` (ISO truth)."""

    name = "mb"

    def __init__(
        self, vehicle: int = 2, rolling_resistance: float = 0.0, variation: Variation | None = None
    ) -> None:
        set_vehicle(self, vehicle, rolling_resistance, variation)  # the package's object p
        self.params = P.pack_mb_params(self.p)  # read once: the kernels' P_* vector
        self.x = np.zeros(E.N_X)  # MB state (SAE, ``mb_eqs``)
        self._f0 = np.zeros(E.N_X)  # input-free derivative at x
        self._w = np.zeros(E.N_W)  # tire results at the last evaluated state
        self._work = np.zeros((N_WORK, E.N_X))
        self._fb = np.zeros(N_FB)

    # -- VehicleModel --------------------------------------------------------------------
    def reset(self, vx0: float, yaw0: float = 0.0) -> None:
        initial_state(float(vx0), float(yaw0), self.p, self.x)
        self._fb[FB_TORQUE : FB_TORQUE + 4] = 0.0
        E.deriv(self.x, self.params, self._w, self._f0)
        self._settle(vx0, yaw0)
        self._to_iso(0.0)

    def _settle(self, vx0: float, yaw0: float) -> None:
        """Let the suspension find its equilibrium, then restore the initial motion (as
        ``MultibodyModel._settle``: ``SETTLE_TIME`` rolling with no drive or brake torque, then
        position, heading and speed put back, wheel speeds scaled; cached per (vehicle, speed,
        f_rr, variation) in this module's own cache)."""
        key = (self.vehicle, float(vx0), self.f_rr, self.variation.key())
        if key not in _SETTLED:  # deterministic, so one settling per process and start
            cmd = Command()
            for _ in range(round(SETTLE_TIME / DT)):
                self.step(DT, cmd)
            if len(_SETTLED) >= MAX_SETTLED:  # a campaign's worker sees many varied cars
                _SETTLED.pop(next(iter(_SETTLED)))
            _SETTLED[key] = (self.x.copy(), self._fb.copy())
        x = self.x
        x[:], self._fb[:] = _SETTLED[key]  # the feedback too: the first step's torques use it
        scale = vx0 / x[E.VX] if x[E.VX] > 0.0 else 1.0
        x[E.X_POS], x[E.Y_POS], x[E.YAW] = 0.0, 0.0, -yaw0
        x[E.VX] = vx0
        for k in range(4):
            x[E.OMEGA + k] *= scale
        E.deriv(x, self.params, self._w, self._f0)

    def step(self, dt: float, cmd: Command) -> None:
        status = _plant_step(
            self.x,
            self._f0,
            self.params,
            self._w,
            self._work,
            self._fb,
            cmd.drive,
            cmd.brake,
            cmd.delta,
            cmd.swa,
            dt,
            self.f_rr,
            self.truth,
        )
        if status == STEP_OK:
            return
        vx = self.x[E.VX]  # a failed step left the state as it was; a stop moved it
        if status == STEP_STANDSTILL:
            raise ModelRangeError(
                f"the multi-body model cannot simulate standstill (vx = {vx:.2f} m/s is below "
                f"{MIN_SPEED} m/s); end the scenario at a higher speed"
            )
        raise ModelRangeError(
            f"the multi-body model cannot continue (vx = {vx:.2f} m/s): a wheel stopped "
            f"or rolled backwards, i.e. the car spun or stopped ({_REASONS[status]})"
        )

    # -- internals -----------------------------------------------------------------------
    def _to_iso(self, swa: float) -> None:
        """Fill ``truth`` from the current state (the tires evaluated at it)."""
        E.tire_forces(self.x, self.params, self._w)
        _fill_truth(self.x, self._f0, self._w, self._fb, swa, self.truth)
