"""The observer of the virtual ECU: Ouahi & Saka's high-gain unknown-input observer (eq. 47/48).

Public API (all kernels compiled with ``common.jit.kernel``, callable from other numba kernels):
    observer_init(x, p, vx0)                     set a sane initial state
    observer_step(x, u, p, dt, mode, y)          one step in place (MODE_PAPER / MODE_EXTENDED)
    observer_substeps(x, u, p, dt, n, mode, y)   n steps with u held
    steering_to_road_wheel(swa, p, u)            DELTA (4) from the steering-wheel angle
    open_loop_step(x, torque, u, p, dt, y)       the paper's open-loop BO model (known torques)
    ekf.ekf_cycle(x, u, p, y, coast)             one 10 ms cycle of the ekf mode (MODE_EKF)
Arrays: ``new_state()``, ``new_input()``, ``new_output()`` (slots in ``ecu.observer.slots``);
parameters: ``load_params(name_or_path).to_array()`` (``ecu.observer.params``).
Modules: ``slots`` (x, u, y slots with units), ``params`` (TOML loading, ``P_*`` slots),
``model`` (paper sec. 2 with the SPEC errata, one right-hand side for all users), ``uio``
(eq. 47/48, integrators, guards, the open-loop BO step); the ekf mode beyond the paper:
``ekf`` (the filter), ``ekf_update`` (its measurement updates), ``ekf_model`` (process, loads,
suspension, tire), ``ekf_params`` (its [estimator] parameters), ``ekf_slots`` (its layout).
Calibration tools: the Burckhardt fit ``tools.identify.tire_burckhardt`` (``vecu tirefit``),
the estimator's parameters ``vecu identify``.
"""

from vecu.ecu.observer.params import VehicleParams, available_params, load_params
from vecu.ecu.observer.slots import (
    MODE_EKF,
    MODE_EXTENDED,
    MODE_NAMES,
    MODE_PAPER,
    N_U,
    N_X,
    N_Y,
    new_input,
    new_output,
    new_state,
)
from vecu.ecu.observer.uio import (
    observer_init,
    observer_step,
    observer_substeps,
    open_loop_step,
    steering_to_road_wheel,
)

__all__ = [
    "MODE_EKF",
    "MODE_EXTENDED",
    "MODE_NAMES",
    "MODE_PAPER",
    "N_U",
    "N_X",
    "N_Y",
    "VehicleParams",
    "available_params",
    "load_params",
    "new_input",
    "new_output",
    "new_state",
    "observer_init",
    "observer_step",
    "observer_substeps",
    "open_loop_step",
    "steering_to_road_wheel",
]
