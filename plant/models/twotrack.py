"""Our two-track model as a plant: the paper's eq. 17 driven by known torques ("BO" model).

The equations are ``plant.models.twotrack_eqs`` (paper sec. 2, eq. 1-17 with the SPEC section 4
errata), the parameters the ``[twotrack]`` table of ``plant/params/vehicle<N>.toml``
(``plant.models.twotrack_params``: the same CommonRoad vehicle as the multi-body plant). The
plant is its own supplier: nothing here comes from the ECU. This adapter closes the loop a
stand-alone plant needs and maps the result to the truth, one plant step of dt:

    torque  T_k = drive_k - brake_k - f_rr R_load,k Fz_k  (``plant.models.base``'s definition,
            each wheel's own radius; Fz of the previous step)
    loads   Fz_k from eq. 16 with the model's own kinematic accelerations at the end of the
            previous step (a plant has no accelerometer: the force balance stands in, a
            one-step lag), held over the step
    model   one classic RK4 step of dt with torque, road-wheel angles and loads held (RK4, not
            Euler: without an observer's correction the free wheel/tire loop is lightly damped
            at low speed)
    truth   Vx, Vy, r, psi, sideslip atan2(Vy, Vx), ax, ay (eq. 1 force balance at the end of
            the step: the kinematic accelerations), wheel speeds, Fx, Fy (wheel frame), Fz (the
            loads of the step), T, road-wheel angles, steering-wheel angle; position integrated
            here (trapezoidal rule on the ground-frame velocity); roll and pitch 0 (no
            suspension)

Everything is ISO 8855. One compiled call per plant step (``_plant_step``), allocation-free.
Range: a state that is not finite or leaves the envelope below (a spin, a runaway wheel) makes
``step`` raise ``plant.models.base.ModelRangeError`` with one sentence.
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel
from vecu.plant import truth as TR
from vecu.plant.models import twotrack_eqs as E
from vecu.plant.models.base import Command, ModelRangeError
from vecu.plant.models.twotrack_params import TwoTrackParams, load_twotrack_params

# Envelope of the model (a road car; beyond it the equations mean nothing).
V_MAX = 150.0  # [m/s] |Vx|, |Vy|
R_MAX = 10.0  # [rad/s] |r|
OMEGA_MAX = 1000.0  # [rad/s] |wheel spin|
F_MAX = 1.0e5  # [N] |tire force|

# Feedback slots ``fb`` of the loop closed around the model (kept between steps).
FB_FZ = 0  # [N] 4 loads of the last step (eq. 16)
FB_AX = 4  # [m/s^2] kinematic ax at the end of the last step
FB_AY = 5  # [m/s^2] kinematic ay at the end of the last step
FB_TORQUE = 6  # [N m] 4 resultant torques of the last step
N_FB = 10


@kernel
def _in_range(q) -> bool:
    ok = abs(q[E.VX]) <= V_MAX and abs(q[E.VY]) <= V_MAX and abs(q[E.R]) <= R_MAX
    ok = ok and math.isfinite(q[E.PSI])
    for k in range(4):
        b = E.wheel_slot(k)
        ok = ok and abs(q[b + E.OMEGA]) <= OMEGA_MAX
        ok = ok and abs(q[b + E.F_LON]) <= F_MAX and abs(q[b + E.F_LAT]) <= F_MAX
    return ok  # NaN fails every comparison


@kernel
def _fill_truth(q, fb, delta, swa: float, truth) -> None:
    truth[TR.VX] = q[E.VX]
    truth[TR.VY] = q[E.VY]
    truth[TR.YAW_RATE] = q[E.R]
    truth[TR.YAW] = q[E.PSI]
    truth[TR.SIDESLIP] = math.atan2(q[E.VY], q[E.VX])  # eq. 6 with atan2
    truth[TR.AX] = fb[FB_AX]
    truth[TR.AY] = fb[FB_AY]
    truth[TR.ROLL] = 0.0
    truth[TR.PITCH] = 0.0
    truth[TR.SWA] = swa
    for k in range(4):
        b = E.wheel_slot(k)
        truth[TR.OMEGA + k] = q[b + E.OMEGA]
        truth[TR.DELTA + k] = delta[k]
        truth[TR.FX + k] = q[b + E.F_LON]
        truth[TR.FY + k] = q[b + E.F_LAT]
        truth[TR.FZ + k] = fb[FB_FZ + k]
        truth[TR.TORQUE + k] = fb[FB_TORQUE + k]


@kernel
def _ground_velocity(q):
    """(dX, dY) [m/s]: the CG's velocity in the ground frame."""
    c = math.cos(q[E.PSI])
    s = math.sin(q[E.PSI])
    return q[E.VX] * c - q[E.VY] * s, q[E.VX] * s + q[E.VY] * c


@kernel
def _plant_step(q, work, fb, veh, wh, drive, brake, delta, swa, dt, truth) -> bool:
    """One plant step (module docstring) in place; False if the model left its range."""
    torque = fb[FB_TORQUE : FB_TORQUE + 4]
    fz = fb[FB_FZ : FB_FZ + 4]
    f_rr = veh[E.V_ROLL_RES]
    for k in range(4):
        # base.resultant_torque's T = drive - brake - f_rr R Fz, with this wheel's radius.
        torque[k] = drive[k] - brake[k] - f_rr * wh[k, E.W_R_LOAD] * fz[k]
    E.wheel_loads(fb[FB_AX], fb[FB_AY], wh, fz)  # the loads of this step (one-step lag)
    vx0, vy0 = _ground_velocity(q)
    E.rk4_step(q, work, torque, delta, fz, veh, wh, dt)
    if not _in_range(q):
        return False
    fb[FB_AX], fb[FB_AY] = E.accelerations(q, delta, veh)
    _fill_truth(q, fb, delta, swa, truth)
    vx1, vy1 = _ground_velocity(q)
    truth[TR.POS_X] += 0.5 * dt * (vx0 + vx1)
    truth[TR.POS_Y] += 0.5 * dt * (vy0 + vy1)
    return True


class TwoTrackModel:
    """The paper's BO model behind ``plant.models.base.VehicleModel``."""

    name = "twotrack"

    def __init__(
        self,
        vehicle: int = 2,
        rolling_resistance: float = 0.0,
        params: TwoTrackParams | None = None,
    ) -> None:
        """CommonRoad vehicle ``vehicle``'s two-track values, or ``params`` if given."""
        self.params = load_twotrack_params(vehicle) if params is None else params
        self.vehicle = vehicle
        self.f_rr = float(rolling_resistance)
        self.veh, self.wh = self.params.arrays(self.f_rr)
        self.mass = self.params.mass
        self.radius = self.params.loaded_radius[0]
        self.wheel_inertia = self.params.wheel_inertia[0]
        self.wheelbase = self.params.wheelbase
        self.truth = TR.new_truth()
        self.q = np.zeros(E.N_Q)  # model state (``twotrack_eqs``)
        self.fb = np.zeros(N_FB)  # loop feedback (slots FB_*)
        self._work = np.zeros((4, E.N_Q))  # RK4 scratch
        self._delta0 = np.zeros(4)

    def reset(self, vx0: float, yaw0: float = 0.0) -> None:
        """Straight ahead at ``vx0`` [m/s]: wheels rolling freely, no tire force, static loads."""
        self.q[:] = 0.0
        self.q[E.VX] = vx0
        self.q[E.PSI] = yaw0
        for k in range(4):
            self.q[E.wheel_slot(k) + E.OMEGA] = vx0 / self.params.rolling_radius[k]
        self.fb[:] = 0.0
        ax, ay = E.accelerations(self.q, self._delta0, self.veh)
        self.fb[FB_AX], self.fb[FB_AY] = ax, ay
        E.wheel_loads(ax, ay, self.wh, self.fb[FB_FZ : FB_FZ + 4])
        self.truth[:] = 0.0
        _fill_truth(self.q, self.fb, self._delta0, 0.0, self.truth)

    def step(self, dt: float, cmd: Command) -> None:
        ok = _plant_step(
            self.q,
            self._work,
            self.fb,
            self.veh,
            self.wh,
            cmd.drive,
            cmd.brake,
            cmd.delta,
            cmd.swa,
            dt,
            self.truth,
        )
        if not ok:
            raise ModelRangeError(
                f"the two-track model cannot continue (vx = {self.truth[TR.VX]:.2f} m/s, "
                f"yaw rate {self.truth[TR.YAW_RATE]:.2f} rad/s): its state left the envelope "
                f"(|v| <= {V_MAX} m/s, |r| <= {R_MAX} rad/s, |wheel spin| <= {OMEGA_MAX} rad/s, "
                f"|F| <= {F_MAX:g} N)"
            )
