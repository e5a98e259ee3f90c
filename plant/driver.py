"""Driver model: runs a scenario's programs against the ground truth.

Inputs (every plant step): time ``t`` [s] and the ``plant.truth`` vector (the driver sees the
true vehicle state: it stands for a test driver or a steering robot, not for the ECU).
Outputs (``Driver.swa``, ``.drive``, ``.pedal`` after ``update``; slots of ``state``):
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

Compiled: the scenario becomes three tables once (``driver_tables``: the constants ``dp``,
the longitudinal segments ``seg``, the lateral points ``pts``) and the driver's state is the
vector ``state`` (slots ``DS_*``); ``driver_update`` is one kernel over them, called by
``Driver.update`` and, inside the compiled plant step, by ``plant.fused``. Its arithmetic is
the former per-step Python's, operation for operation (``py_max``/``py_min`` are Python's
``max``/``min`` of two floats, signed zeros and NaN included), so the demands are bit-identical
(``tests/plant_models/test_stepping.py``).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.errors import ConfigError
from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.actuators import PlantParams, py_max, py_min
from vecu.plant.scenarios import LateralProgram, Scenario

G = 9.81  # [m/s^2]
SPEED_KP = 1.5  # [1/s] speed PI, acceleration per speed error
SPEED_KI = 0.6  # [1/s^2]
ACC_LIMIT = 8.0  # [m/s^2] clamp of the speed controller's acceleration demand
YAW_KP = 0.05  # [s] road-wheel angle per yaw-rate error
YAW_KI = 0.6  # [-] road-wheel angle per integrated yaw-rate error
STEER_I_LIMIT = 0.05  # [rad] clamp of the yaw integrator's road-wheel contribution

# constants ``dp``
DP_MASS, DP_RADIUS, DP_WHEELBASE, DP_STEER_RATIO, DP_MAX_DRIVE, DP_RR, DP_BRAKE_GAIN = range(7)
DP_LAT_MODE, DP_HOLD_FROM, DP_START, DP_FREQ, DP_AMP, DP_DWELL, DP_DIR = range(7, 14)
N_DP = 14
LAT_CURVATURE, LAT_SWA, LAT_SINE = 0.0, 1.0, 2.0  # DP_LAT_MODE
LAT_CODES = {"curvature": LAT_CURVATURE, "swa": LAT_SWA, "sine_with_dwell": LAT_SINE}
# columns of the segment table ``seg``, one row per longitudinal segment
SEG_T, SEG_MODE, SEG_SPEED, SEG_THROTTLE, SEG_BRAKE = range(5)
SEG_SPEED_MODE, SEG_PEDAL_MODE = 0.0, 1.0  # SEG_MODE
LONG_CODES = {"speed": SEG_SPEED_MODE, "pedal": SEG_PEDAL_MODE}
# state ``state``
DS_SWA = 0  # [rad] steering-wheel angle demand
DS_DRIVE = 1  # [N m] drive torque demand
DS_PEDAL = 2  # [N] pedal force
DS_SEG = 3  # [-] index of the active longitudinal segment (-1: none yet)
DS_I_SPEED = 4  # [m/s] integrated speed error
DS_I_YAW = 5  # [rad] integrated yaw-rate error
DS_HELD = 6  # [rad] held steering-wheel angle (curvature mode, from hold_from)
DS_HAS_HELD = 7  # [-] 1 once DS_HELD is set
N_DS = 8


@kernel
def bisect_col(tab, col, x) -> int:
    """``bisect.bisect_right`` of ``x`` in column ``col`` of ``tab`` (sorted ascending)."""
    lo = 0
    hi = tab.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if x < tab[mid, col]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@kernel
def interp_table(pts, t):
    """Piecewise-linear interpolation in ``pts`` rows (t, value), held constant outside."""
    i = bisect_col(pts, 0, t)
    n = pts.shape[0]
    if i == 0:
        return pts[0, 1]
    if i == n:
        return pts[n - 1, 1]
    t0, v0, t1, v1 = pts[i - 1, 0], pts[i - 1, 1], pts[i, 0], pts[i, 1]
    return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


@kernel
def sine_dwell(dp, t):
    """Steering-wheel angle [rad] of the sine-with-dwell program (``dp``) at ``t`` [s]."""
    f = dp[DP_FREQ]
    amp = math.radians(dp[DP_AMP]) * dp[DP_DIR]
    tau = t - dp[DP_START]
    t_peak = 0.75 / f  # second peak (3/4 period)
    if tau <= 0.0:
        return 0.0
    if tau <= t_peak:
        return amp * math.sin(2.0 * math.pi * f * tau)
    if tau <= t_peak + dp[DP_DWELL]:
        return -amp
    tau -= dp[DP_DWELL]
    if tau <= 1.0 / f:
        return amp * math.sin(2.0 * math.pi * f * tau)
    return 0.0


@kernel
def _longitudinal(dp, seg, ds, t, vx, dt) -> None:
    i = bisect_col(seg, SEG_T, t) - 1
    if i != ds[DS_SEG]:
        ds[DS_SEG] = i
        ds[DS_I_SPEED] = 0.0
    row = i if i >= 0 else i + seg.shape[0]  # as Python's segments[i]
    if seg[row, SEG_MODE] == SEG_PEDAL_MODE:
        ds[DS_DRIVE] = seg[row, SEG_THROTTLE] * dp[DP_MAX_DRIVE]
        ds[DS_PEDAL] = seg[row, SEG_BRAKE]
        return
    err = seg[row, SEG_SPEED] - vx
    acc = SPEED_KP * err + SPEED_KI * ds[DS_I_SPEED]
    if abs(acc) < ACC_LIMIT:  # anti-windup: integrate only when not clamped
        ds[DS_I_SPEED] += err * dt
    acc = py_min(py_max(acc, -ACC_LIMIT), ACC_LIMIT)
    torque = dp[DP_MASS] * dp[DP_RADIUS] * (acc + dp[DP_RR] * G)
    ds[DS_DRIVE] = py_max(torque, 0.0)
    gain = dp[DP_BRAKE_GAIN]
    ds[DS_PEDAL] = py_max(-torque, 0.0) / gain if gain > 0.0 else 0.0


@kernel
def _lateral(dp, pts, ds, t, vx, r, dt):
    mode = dp[DP_LAT_MODE]
    if mode == LAT_SWA:
        return math.radians(interp_table(pts, t))
    if mode == LAT_SINE:
        return sine_dwell(dp, t)
    if t >= dp[DP_HOLD_FROM]:
        if ds[DS_HAS_HELD] == 0.0:
            ds[DS_HELD] = ds[DS_SWA]  # the last demand before hold_from
            ds[DS_HAS_HELD] = 1.0
        return ds[DS_HELD]
    kappa = interp_table(pts, t)
    err = kappa * vx - r
    ds[DS_I_YAW] += err * dt
    lim = STEER_I_LIMIT / YAW_KI
    ds[DS_I_YAW] = py_min(py_max(ds[DS_I_YAW], -lim), lim)
    delta = dp[DP_WHEELBASE] * kappa + YAW_KP * err + YAW_KI * ds[DS_I_YAW]
    return dp[DP_STEER_RATIO] * delta


@kernel
def driver_update(dp, seg, pts, ds, t, truth, dt) -> None:
    """The demands for the step that starts at ``t`` [s] into ``ds`` (DS_SWA, DRIVE, PEDAL)."""
    _longitudinal(dp, seg, ds, t, truth[T.VX], dt)
    ds[DS_SWA] = _lateral(dp, pts, ds, t, truth[T.VX], truth[T.YAW_RATE], dt)


def lateral_params(lat: LateralProgram, dp: np.ndarray | None = None) -> np.ndarray:
    """The lateral program's slots of ``dp`` (a new vector if None)."""
    dp = np.zeros(N_DP) if dp is None else dp
    dp[DP_LAT_MODE] = LAT_CODES[lat.mode]
    dp[DP_HOLD_FROM], dp[DP_START], dp[DP_FREQ] = lat.hold_from, lat.start, lat.frequency
    dp[DP_AMP], dp[DP_DWELL], dp[DP_DIR] = lat.amplitude, lat.dwell, lat.direction
    return dp


def point_table(points: tuple[tuple[float, float], ...]) -> np.ndarray:
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def driver_tables(
    scenario: Scenario, params: PlantParams, mass: float, radius: float, wheelbase: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dp, seg, pts): the driver's constants, segment table and lateral points."""
    lat = scenario.lateral
    if not scenario.longitudinal:
        raise ConfigError(f"scenario {scenario.name!r} has no longitudinal segment")
    if lat.mode != "sine_with_dwell" and not lat.points:
        raise ConfigError(f"scenario {scenario.name!r}: lateral mode {lat.mode} needs points")
    dp = lateral_params(lat)
    dp[DP_MASS], dp[DP_RADIUS], dp[DP_WHEELBASE] = mass, radius, wheelbase
    dp[DP_STEER_RATIO], dp[DP_MAX_DRIVE] = params.steering_ratio, params.max_drive_torque
    dp[DP_RR], dp[DP_BRAKE_GAIN] = params.rolling_resistance, params.brake_gain
    rows = [(s.t, LONG_CODES[s.mode], s.speed, s.throttle, s.brake_force)
            for s in scenario.longitudinal]  # fmt: skip
    seg = np.array(rows, dtype=np.float64)
    return dp, seg, point_table(lat.points)


def interp(points: tuple[tuple[float, float], ...], times: list[float], t: float) -> float:
    """Piecewise-linear interpolation in ``points`` (held constant outside); ``times`` are
    the points' times (kept for the callers; the table holds them)."""
    return float(interp_table(point_table(points), t))


def sine_with_dwell(lat: LateralProgram, t: float) -> float:
    """Steering-wheel angle [rad] of the sine-with-dwell program at ``t`` [s]."""
    return float(sine_dwell(lateral_params(lat), t))


class Driver:
    """Closed-loop / open-loop driver of one scenario (state in ``state``, slots ``DS_*``)."""

    def __init__(
        self, scenario: Scenario, params: PlantParams, mass: float, radius: float, wheelbase: float
    ) -> None:
        self.scenario = scenario
        self.params = params
        self.mass = mass  # [kg]
        self.radius = radius  # [m]
        self.wheelbase = wheelbase  # [m]
        self.dp, self.seg, self.pts = driver_tables(scenario, params, mass, radius, wheelbase)
        self.state = np.zeros(N_DS)
        self.reset()

    def reset(self) -> None:
        self.state[:] = 0.0
        self.state[DS_SEG] = -1.0

    @property
    def swa(self) -> float:
        return float(self.state[DS_SWA])

    @property
    def drive(self) -> float:
        return float(self.state[DS_DRIVE])

    @property
    def pedal(self) -> float:
        return float(self.state[DS_PEDAL])

    def update(self, t: float, truth, dt: float) -> None:
        """Compute the demands for the step that starts at ``t`` [s]."""
        driver_update(self.dp, self.seg, self.pts, self.state, t, truth, dt)
