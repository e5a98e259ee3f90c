"""The high-gain unknown-input observer (paper eq. 47/48, corrected) and the open-loop BO model.

Observer (SPEC section 4), per wheel ij, with w the measured wheel speed:
    dw^ = (-R_l Fx^ + T^) / Iw + 2 theta (w - w^)          (eq. 47/48, first line)
    dT^ = theta^2 Iw (w - w^)                               (eq. 47 second line as a derivative:
                                                             G1 = diag(1/Iw), G1+ = diag(Iw))
    dX^ = f_X(w, X^, u)                                     (G_X = 0: no correction of X^)
X = (Vx, Vy, r, Fx_ij, Fy_ij) and psi (erratum 8) follow ``ecu.observer.model.deriv``.
``MODE_EXTENDED`` (beyond the paper, kept separate so the paper's observer stays comparable):
    dr^  += k_r (r_meas - r^)                     measured yaw rate injected into r^
    dVy^ += k_vy (ay_meas - ay^) + k_rvy (r_meas - r^)  (k_vy a blend in [0, 0.9]: with
                                       k_vy >= 1 the Vy^ loop loses the tires' damping)
    dFy^_ij += k_fy M (ay_meas - ay^) Fz_ij / sum Fz
    loads from ax, ay low-passed with tau_load (suspension lag), a roll-stiffness front share and
    an effective load-transfer height; ax, ay corrected for the gravity seen by a rolled/pitched
    body (roll/pitch gradients), also in the ay error above.
    Longitudinal channel (the ABS ripple, ~0.09 rad/s RMS, would otherwise reach F^x directly):
    slips from w^ (not the measured w), their own relaxation length sigma_x,ext, and
    dFx^_ij += k_fx M (ax_meas - b_ax - ax^) Fz_ij / sum Fz        (force balance, eq. 1)
    db_ax = (ax_meas - ax_tires - b_ax) / tau_b                     (slow accelerometer offset)
    dVx^ += k_vx (ax_meas - b_ax - ax^)                             (blend, k_vx < 1)
    with ax_meas, ay_meas compensated for a pitch and roll that lag like the loads.
    (equations and reasons: ``ecu.observer.model`` docstring). Explicit Euler needs
    (v / sigma_x,ext + k_fx) dt < 1 for a non-oscillating F^x (1 ms: k_fx up to ~500 /s).

All public functions are numba kernels over preallocated arrays (slots in ``slots``, parameters
from ``VehicleParams.to_array()``), callable from other kernels, allocation-free. Every step
sanitises its input in place (non-finite -> neutral, clamped to physical ranges) and clamps the
state, so no NaN or inf comes out for any finite (or even non-finite) input, any dt.
"""

from __future__ import annotations

from vecu.common.jit import kernel
from vecu.ecu.observer.model import KIND_EXTENDED, KIND_OPEN, KIND_PAPER, deriv, tilt_compensated
from vecu.ecu.observer.params import (
    P_CONV_TIME,
    P_CONV_TOL,
    P_INTEGRATOR,
    P_LOAD_TAU,
    P_REAR_TOE,
    P_RR,
    P_STEER_RATIO,
    P_V_LOW,
)
from vecu.ecu.observer.slots import (
    AX,
    AXF,
    AY,
    AYF,
    BAX,
    CONV_T,
    CONVERGED,
    DELTA,
    FX,
    FY,
    INNOV,
    INNOV_F,
    MODE_EXTENDED,
    N_ODE,
    OMEGA,
    PSI,
    VX,
    VY,
    WORK_ACC,
    WORK_DX,
    WORK_STAGE,
    WORK_X0,
    YAW_RATE,
    R,
    T,
    W,
)

# Sanity bounds (physical envelope of a road car; beyond them the model means nothing).
W_MAX = 1000.0  # [rad/s] wheel speed (~340 m/s at R = 0.34 m)
V_MAX = 150.0  # [m/s] chassis speeds
R_MAX = 10.0  # [rad/s] yaw rate
F_MAX = 1.0e5  # [N] tire force
T_MAX = 5.0e4  # [N m] wheel torque
A_MAX = 100.0  # [m/s^2] accelerations
D_MAX = 1.2  # [rad] road-wheel angle
PSI_MAX = 1.0e6  # [rad] yaw angle (unwrapped)
INNOV_TAU = 0.02  # [s] low-pass of the convergence innovation


@kernel
def _clamp(v: float, lo: float, hi: float, nan_value: float) -> float:
    if v != v:  # NaN
        return nan_value
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@kernel
def _sanitise_input(x, u) -> None:
    """In place: non-finite entries -> neutral values, then physical ranges."""
    for k in range(4):
        # A missing wheel speed is replaced by the estimate: zero innovation, T^ holds.
        u[OMEGA + k] = _clamp(u[OMEGA + k], -W_MAX, W_MAX, x[W + k])
        u[DELTA + k] = _clamp(u[DELTA + k], -D_MAX, D_MAX, 0.0)
    u[AX] = _clamp(u[AX], -A_MAX, A_MAX, 0.0)
    u[AY] = _clamp(u[AY], -A_MAX, A_MAX, 0.0)
    u[YAW_RATE] = _clamp(u[YAW_RATE], -R_MAX, R_MAX, x[R])


@kernel
def _clamp_state(x) -> None:
    for k in range(4):
        x[W + k] = _clamp(x[W + k], -W_MAX, W_MAX, 0.0)
        x[FX + k] = _clamp(x[FX + k], -F_MAX, F_MAX, 0.0)
        x[FY + k] = _clamp(x[FY + k], -F_MAX, F_MAX, 0.0)
        x[T + k] = _clamp(x[T + k], -T_MAX, T_MAX, 0.0)
    x[VX] = _clamp(x[VX], -V_MAX, V_MAX, 0.0)
    x[VY] = _clamp(x[VY], -V_MAX, V_MAX, 0.0)
    x[R] = _clamp(x[R], -R_MAX, R_MAX, 0.0)
    x[PSI] = _clamp(x[PSI], -PSI_MAX, PSI_MAX, 0.0)
    x[AXF] = _clamp(x[AXF], -A_MAX, A_MAX, 0.0)
    x[AYF] = _clamp(x[AYF], -A_MAX, A_MAX, 0.0)
    x[BAX] = _clamp(x[BAX], -A_MAX, A_MAX, 0.0)


@kernel
def _integrate(x, u, p, dt: float, kind: int, y) -> None:
    """One explicit Euler or classic RK4 step of x[0:N_ODE] (scratch in x[WORK_*])."""
    if p[P_INTEGRATOR] == 1.0:
        for i in range(N_ODE):
            x[WORK_X0 + i] = x[i]
        # k1
        deriv(x, 0, WORK_DX, u, p, kind, y, False)
        for i in range(N_ODE):
            x[WORK_ACC + i] = x[WORK_DX + i]
            x[WORK_STAGE + i] = x[WORK_X0 + i] + 0.5 * dt * x[WORK_DX + i]
        # k2
        deriv(x, WORK_STAGE, WORK_DX, u, p, kind, y, False)
        for i in range(N_ODE):
            x[WORK_ACC + i] += 2.0 * x[WORK_DX + i]
            x[WORK_STAGE + i] = x[WORK_X0 + i] + 0.5 * dt * x[WORK_DX + i]
        # k3
        deriv(x, WORK_STAGE, WORK_DX, u, p, kind, y, False)
        for i in range(N_ODE):
            x[WORK_ACC + i] += 2.0 * x[WORK_DX + i]
            x[WORK_STAGE + i] = x[WORK_X0 + i] + dt * x[WORK_DX + i]
        # k4
        deriv(x, WORK_STAGE, WORK_DX, u, p, kind, y, False)
        for i in range(N_ODE):
            x[i] = x[WORK_X0 + i] + dt / 6.0 * (x[WORK_ACC + i] + x[WORK_DX + i])
    else:
        deriv(x, 0, WORK_DX, u, p, kind, y, False)
        for i in range(N_ODE):
            x[i] += dt * x[WORK_DX + i]
    if kind == KIND_EXTENDED and p[P_LOAD_TAU] <= 2.0 * dt:
        # A lag shorter than the step is no lag: take the measurement (keeps Euler stable).
        x[AXF], x[AYF] = tilt_compensated(u, p)


@kernel
def _outputs(x, u, p, dt: float, kind: int, y) -> None:
    """Derived outputs of the post-step state, and the convergence monitor."""
    deriv(x, 0, WORK_DX, u, p, kind, y, True)
    e_max = 0.0
    if kind != KIND_OPEN:
        for k in range(4):
            e = abs(u[OMEGA + k] - x[W + k])
            if e > e_max:
                e_max = e
        a = dt / INNOV_TAU
        if a > 1.0:
            a = 1.0
        x[INNOV_F] += a * (e_max - x[INNOV_F])
        if x[INNOV_F] < p[P_CONV_TOL] and abs(x[VX]) >= p[P_V_LOW]:
            x[CONV_T] += dt
        else:
            x[CONV_T] = 0.0
        if x[CONV_T] > 1.0e6:
            x[CONV_T] = 1.0e6
    y[INNOV] = e_max
    y[CONVERGED] = 1.0 if (kind != KIND_OPEN and x[CONV_T] >= p[P_CONV_TIME]) else 0.0


@kernel
def observer_init(x, p, vx0: float) -> None:
    """Sane initial state: wheel speeds vx0 / R, Vx = vx0, forces 0 (static loads), T^ = 0."""
    for i in range(x.shape[0]):
        x[i] = 0.0
    v = _clamp(vx0, -V_MAX, V_MAX, 0.0)
    for k in range(4):
        x[W + k] = v / p[P_RR + k]
    x[VX] = v


@kernel
def observer_step(x, u, p, dt: float, mode: int, y) -> None:
    """One observer step in place (Euler or RK4 per p); mode MODE_PAPER=0 or MODE_EXTENDED=1.

    x: state (N_X), u: measured input (N_U, sanitised in place), p: parameter array,
    dt: step [s] (dt <= 0 or non-finite: nothing is integrated, y is refreshed), y: outputs (N_Y).
    """
    kind = KIND_EXTENDED if mode == MODE_EXTENDED else KIND_PAPER
    _sanitise_input(x, u)
    if dt > 0.0 and dt < 1.0e3:
        _integrate(x, u, p, dt, kind, y)
        _clamp_state(x)
        _outputs(x, u, p, dt, kind, y)
    else:
        _outputs(x, u, p, 0.0, kind, y)


@kernel
def observer_substeps(x, u, p, dt: float, n: int, mode: int, y) -> None:
    """n observer steps of dt with u held (the ECU runs 10 x 1 ms per 10 ms input frame)."""
    for _ in range(n):
        observer_step(x, u, p, dt, mode, y)


@kernel
def steering_to_road_wheel(swa: float, p, u) -> None:
    """DELTA (4) from the steering-wheel angle [rad]: front swa / ratio, rear toe-in.

    Toe-in steers the rear left wheel right (negative) and the rear right wheel left (ISO).
    """
    df = swa / p[P_STEER_RATIO]
    u[DELTA + 0] = df
    u[DELTA + 1] = df
    u[DELTA + 2] = -p[P_REAR_TOE]
    u[DELTA + 3] = p[P_REAR_TOE]


@kernel
def open_loop_step(x, torque, u, p, dt: float, y) -> None:
    """One step of the paper's open-loop "BO" model (eq. 17) driven by KNOWN torques.

    torque: 4 resultant wheel torques [N m] (drive - brake - rolling resistance), copied into
    x[T]. Same equations as the observer's model; the wheel-speed state integrates freely (u's
    OMEGA and YAW_RATE are ignored). The loads use u[AX], u[AY] (eq. 16): a self-contained plant
    feeds back the model's own kinematic accelerations y[AX_MODEL], y[AY_MODEL] into u[AX],
    u[AY] after each step (one-step lag). y holds FZ, AX_MODEL, AY_MODEL, slips, mu, ...
    Below ~4 m/s the free wheel/tire loop is lightly damped: use RK4 (p integrator) for a plant.
    """
    _sanitise_input(x, u)
    for k in range(4):
        x[T + k] = _clamp(torque[k], -T_MAX, T_MAX, 0.0)
    if dt > 0.0 and dt < 1.0e3:
        _integrate(x, u, p, dt, KIND_OPEN, y)
        _clamp_state(x)
    _outputs(x, u, p, dt, KIND_OPEN, y)
