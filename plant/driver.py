"""Driver model: runs a scenario's programs against the ground truth.

Inputs (every plant step): time ``t`` [s] and the ``plant.truth`` vector (the driver sees the
true vehicle state: it stands for a test driver or a steering robot, not for the ECU).
Outputs (attributes after ``update``):
    swa    [rad]  steering-wheel angle demand (ISO, positive left)
    drive  [N m]  total drive torque demand at the wheels (>= 0)
    pedal  [N]    brake pedal force (>= 0)

Longitudinal (``scenario.longitudinal`` segments):
    speed   PI on the speed error, output an acceleration demand turned into a wheel torque
            ``m R a`` (plus the rolling-resistance feed-forward ``f_rr m g R``); a positive
            torque goes to the powertrain, a negative one to the brake pedal (``/ brake_gain``);
            integrator clamped (anti-windup), reset on every segment change
    pedal   open loop: ``throttle * max_drive_torque`` and ``brake_force``
Lateral (``scenario.lateral``):
    curvature        path-curvature following: yaw-rate reference ``r_ref = kappa(t) Vx``,
                     road-wheel angle ``delta = L kappa + Kp (r_ref - r) + Ki int(r_ref - r)``
                     (kinematic feed-forward plus PI), steering wheel ``ratio delta``, held
                     from ``hold_from``
    swa              open loop, piecewise-linear steering-wheel angle table [deg]
    sine_with_dwell  ``A sin(2 pi f (t - t0))`` up to the second peak (3/4 period), held at
                     that peak for ``dwell``, then the last quarter period back to zero
"""

from __future__ import annotations

import bisect
import math

from plant import truth as T
from plant.actuators import PlantParams
from plant.scenarios import LateralProgram, Scenario

G = 9.81  # [m/s^2]
SPEED_KP = 1.5  # [1/s] speed PI, acceleration per speed error
SPEED_KI = 0.6  # [1/s^2]
ACC_LIMIT = 8.0  # [m/s^2] clamp of the speed controller's acceleration demand
YAW_KP = 0.05  # [s] road-wheel angle per yaw-rate error
YAW_KI = 0.6  # [-] road-wheel angle per integrated yaw-rate error
STEER_I_LIMIT = 0.05  # [rad] clamp of the yaw integrator's road-wheel contribution


def interp(points: tuple[tuple[float, float], ...], times: list[float], t: float) -> float:
    """Piecewise-linear interpolation in ``points`` (held constant outside)."""
    i = bisect.bisect_right(times, t)
    if i == 0:
        return points[0][1]
    if i == len(points):
        return points[-1][1]
    (t0, v0), (t1, v1) = points[i - 1], points[i]
    return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


def sine_with_dwell(lat: LateralProgram, t: float) -> float:
    """Steering-wheel angle [rad] of the sine-with-dwell program at ``t`` [s]."""
    amp = math.radians(lat.amplitude) * lat.direction
    tau = t - lat.start
    t_peak = 0.75 / lat.frequency  # second peak (3/4 period)
    if tau <= 0.0:
        return 0.0
    if tau <= t_peak:
        return amp * math.sin(2.0 * math.pi * lat.frequency * tau)
    if tau <= t_peak + lat.dwell:
        return -amp
    tau -= lat.dwell
    if tau <= 1.0 / lat.frequency:
        return amp * math.sin(2.0 * math.pi * lat.frequency * tau)
    return 0.0


class Driver:
    """Closed-loop / open-loop driver of one scenario."""

    def __init__(
        self, scenario: Scenario, params: PlantParams, mass: float, radius: float, wheelbase: float
    ) -> None:
        self.scenario = scenario
        self.params = params
        self.mass = mass  # [kg]
        self.radius = radius  # [m]
        self.wheelbase = wheelbase  # [m]
        self._seg_t = [s.t for s in scenario.longitudinal]
        self._lat_t = [p[0] for p in scenario.lateral.points]
        self.reset()

    def reset(self) -> None:
        self.swa = 0.0
        self.drive = 0.0
        self.pedal = 0.0
        self._seg = -1
        self._i_speed = 0.0  # [m/s] integrated speed error
        self._i_yaw = 0.0  # [rad] integrated yaw-rate error
        self._held: float | None = None  # held steering-wheel angle (curvature mode)

    def update(self, t: float, truth, dt: float) -> None:
        """Compute the demands for the step that starts at ``t`` [s]."""
        self._longitudinal(t, truth, dt)
        self.swa = self._lateral(t, truth, dt)

    def _longitudinal(self, t: float, truth, dt: float) -> None:
        p = self.params
        i = bisect.bisect_right(self._seg_t, t) - 1
        seg = self.scenario.longitudinal[i]
        if i != self._seg:
            self._seg = i
            self._i_speed = 0.0
        if seg.mode == "pedal":
            self.drive = seg.throttle * p.max_drive_torque
            self.pedal = seg.brake_force
            return
        err = seg.speed - truth[T.VX]
        acc = SPEED_KP * err + SPEED_KI * self._i_speed
        if abs(acc) < ACC_LIMIT:  # anti-windup: integrate only when not clamped
            self._i_speed += err * dt
        acc = min(max(acc, -ACC_LIMIT), ACC_LIMIT)
        torque = self.mass * self.radius * (acc + p.rolling_resistance * G)
        self.drive = max(torque, 0.0)
        self.pedal = max(-torque, 0.0) / p.brake_gain if p.brake_gain > 0.0 else 0.0

    def _lateral(self, t: float, truth, dt: float) -> float:
        lat = self.scenario.lateral
        if lat.mode == "swa":
            return math.radians(interp(lat.points, self._lat_t, t))
        if lat.mode == "sine_with_dwell":
            return sine_with_dwell(lat, t)
        if t >= lat.hold_from:
            if self._held is None:
                self._held = self.swa
            return self._held
        kappa = interp(lat.points, self._lat_t, t)
        err = kappa * truth[T.VX] - truth[T.YAW_RATE]
        self._i_yaw += err * dt
        lim = STEER_I_LIMIT / YAW_KI
        self._i_yaw = min(max(self._i_yaw, -lim), lim)
        delta = self.wheelbase * kappa + YAW_KP * err + YAW_KI * self._i_yaw
        return self.params.steering_ratio * delta
