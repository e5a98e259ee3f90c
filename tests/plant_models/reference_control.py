"""The plant's per-step Python before issue 25: the driver, the actuators and the step's glue,
kept verbatim as the reference the compiled ones are held to (``test_stepping.py``).

``ReferenceControl(sim)`` is a driver and actuators of its own on ``sim``'s scenario and
parameters; ``command(t, truth, dt)`` returns the ``Command`` the former ``Simulation.step``
gave the model for the step that starts at ``t``.
"""

from __future__ import annotations

import bisect
import math

from vecu.plant import truth as T
from vecu.plant.actuators import PlantParams
from vecu.plant.models.base import Command
from vecu.plant.scenarios import LateralProgram, Scenario

G = 9.81
SPEED_KP = 1.5
SPEED_KI = 0.6
ACC_LIMIT = 8.0
YAW_KP = 0.05
YAW_KI = 0.6
STEER_I_LIMIT = 0.05


def interp(points, times, t):
    i = bisect.bisect_right(times, t)
    if i == 0:
        return points[0][1]
    if i == len(points):
        return points[-1][1]
    (t0, v0), (t1, v1) = points[i - 1], points[i]
    return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


def sine_with_dwell(lat: LateralProgram, t: float) -> float:
    amp = math.radians(lat.amplitude) * lat.direction
    tau = t - lat.start
    t_peak = 0.75 / lat.frequency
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
    def __init__(self, scenario: Scenario, params: PlantParams, mass, radius, wheelbase):
        self.scenario = scenario
        self.params = params
        self.mass = mass
        self.radius = radius
        self.wheelbase = wheelbase
        self._seg_t = [s.t for s in scenario.longitudinal]
        self._lat_t = [p[0] for p in scenario.lateral.points]
        self.swa = 0.0
        self.drive = 0.0
        self.pedal = 0.0
        self._seg = -1
        self._i_speed = 0.0
        self._i_yaw = 0.0
        self._held = None

    def update(self, t, truth, dt):
        self._longitudinal(t, truth, dt)
        self.swa = self._lateral(t, truth, dt)

    def _longitudinal(self, t, truth, dt):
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
        if abs(acc) < ACC_LIMIT:
            self._i_speed += err * dt
        acc = min(max(acc, -ACC_LIMIT), ACC_LIMIT)
        torque = self.mass * self.radius * (acc + p.rolling_resistance * G)
        self.drive = max(torque, 0.0)
        self.pedal = max(-torque, 0.0) / p.brake_gain if p.brake_gain > 0.0 else 0.0

    def _lateral(self, t, truth, dt):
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


class Actuators:
    def __init__(self, params: PlantParams, dt: float):
        self.params = params
        self._max_dswa = params.max_steer_rate * params.steering_ratio * dt
        self._g_brake = 1.0 - math.exp(-dt / params.brake_tau)
        self._g_drive = 1.0 - math.exp(-dt / params.drive_tau)
        self.swa = 0.0
        self.pressure = 0.0
        self.drive = 0.0

    def update(self, swa_demand, drive_demand, pedal_force, omega_driven, cmd):
        p = self.params
        dswa = min(max(swa_demand - self.swa, -self._max_dswa), self._max_dswa)
        self.swa += dswa
        delta = self.swa / p.steering_ratio
        cmd.swa = self.swa
        cmd.delta[0] = delta
        cmd.delta[1] = delta
        cmd.delta[2] = 0.0
        cmd.delta[3] = 0.0
        self.pressure += self._g_brake * (max(pedal_force, 0.0) - self.pressure)
        tb = p.brake_gain * self.pressure
        cmd.brake[0] = cmd.brake[1] = 0.5 * p.brake_balance_front * tb
        cmd.brake[2] = cmd.brake[3] = 0.5 * (1.0 - p.brake_balance_front) * tb
        limit = p.max_drive_torque
        if omega_driven > 1.0:
            limit = min(limit, p.max_drive_power / omega_driven)
        demand = min(max(drive_demand, 0.0), limit)
        self.drive += self._g_drive * (demand - self.drive)
        cmd.drive[0] = cmd.drive[1] = 0.5 * p.drive_share_front * self.drive
        cmd.drive[2] = cmd.drive[3] = 0.5 * (1.0 - p.drive_share_front) * self.drive


class ReferenceControl:
    """The former ``Simulation.step``'s steps 1-2 for ``sim``'s scenario and car."""

    def __init__(self, sim) -> None:
        m = sim.model
        self.driver = Driver(sim.scenario, sim.params, m.mass, m.radius, m.wheelbase)
        self.actuators = Actuators(sim.params, sim.dt)
        share = sim.params.drive_share_front
        self._w_front, self._w_rear = 0.5 * share, 0.5 * (1.0 - share)
        self.cmd = Command()

    def command(self, t: float, truth, dt: float) -> Command:
        d = self.driver
        d.update(t, truth, dt)
        w = truth[T.OMEGA : T.OMEGA + 4]
        omega_driven = self._w_front * (w[0] + w[1]) + self._w_rear * (w[2] + w[3])
        self.actuators.update(d.swa, d.drive, d.pedal, omega_driven, self.cmd)
        return self.cmd
