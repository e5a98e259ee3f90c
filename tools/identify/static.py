"""Static axle loads and the geometry the load model implies (reported for the user's checks).

The static loads are the load model's c0 (``tools.identify.loads``: the model at rest,
fitted with the other terms). Per axle: F_front = c0_FL + c0_FR, F_rear = c0_RL + c0_RR [N].
They imply (compare with the base file's [vehicle]; a large difference means a wrong mass or
geometry in the base, or a loaded car):
    mass   M  = (F_front + F_rear) / g                                       [kg]
    lf        = L F_rear / (F_front + F_rear)    (L = lf + lr of the base)     [m]
At steady state (filters settled, rates zero, small accelerations) the transfer per m/s^2 is
    longitudinal   d(F_front)/d ax = (c1 + c2)_FL + (c1 + c2)_FR = -M h / L,
                   d(F_rear)/d ax = +M h / L  ->  h = L (S_rear - S_front) / (2 M)
    lateral        roll moment per m/s^2: E_f (g_FR - g_FL) + E_r (g_RR - g_RL) = M h_roll,
                   g = c3 + c4 per wheel, E the half-tracks of the base
so the CG height h [m] (pitch: the CG height the brakes see), the lateral load-transfer height
h_roll [m] (above h on a body that rolls: ``[observer] load_height`` of the extended mode) and
the front roll-stiffness share E_f (g_FR - g_FL) / (M h_roll) [-] (``roll_share_front``).
The estimator does not read these; ``vecu identify`` prints and writes them into the JSON.

``quiet_loads`` is the independent check of c0: the mean truth load over the stretches where
every acceleration (direct and filtered) is below ``QUIET`` (needs ``MIN_QUIET`` rows).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.ecu.observer import VehicleParams
from vecu.plant import truth as T
from vecu.tools.identify.loads import LoadFit, features, scored_rows
from vecu.tools.identify.suspension import SuspensionFit
from vecu.tools.identify.table import RunTable

QUIET = 0.15  # [m/s^2]
MIN_QUIET = 20  # rows


@dataclass(frozen=True)
class StaticReport:
    wheel_loads: tuple[float, float, float, float]  # [N] c0 FL, FR, RL, RR
    front_axle: float  # [N]
    rear_axle: float  # [N]
    mass: float  # [kg] implied
    lf: float  # [m] implied
    cg_height: float  # [m] implied by the longitudinal transfer
    load_height: float  # [m] implied by the lateral transfer (roll included)
    roll_share_front: float  # [-]
    quiet_loads: tuple[float, ...] | None  # [N] check: mean load on quiet rows (None: too few)
    quiet_rows: int


def quiet_loads(
    tables: Sequence[RunTable], susp: SuspensionFit
) -> tuple[tuple[float, ...] | None, int]:
    """(mean truth Fz per wheel on quiet rows, their count); None when fewer than MIN_QUIET."""
    rows = []
    for tb in tables:
        f = features(tb.truth[:, T.AX], tb.truth[:, T.AY], susp)
        quiet = np.all(np.abs(f[:, 1:5]) < QUIET, axis=1) & scored_rows(tb)
        rows.append(tb.truth[quiet, T.FZ : T.FZ + 4])
    fz = np.concatenate(rows) if rows else np.zeros((0, 4))
    if fz.shape[0] < MIN_QUIET:
        return None, int(fz.shape[0])
    return tuple(float(v) for v in fz.mean(axis=0)), int(fz.shape[0])


def static_report(
    fit: LoadFit, base: VehicleParams, tables: Sequence[RunTable], susp: SuspensionFit
) -> StaticReport:
    """The implied static loads and geometry (module docstring)."""
    c = fit.coef
    g = base.gravity
    c0 = c[:, 0]
    front, rear = float(c0[0] + c0[1]), float(c0[2] + c0[3])
    total = front + rear
    mass = total / g
    wheelbase = base.wheelbase
    s_long = c[:, 1] + c[:, 2]
    h = wheelbase * float((s_long[2] + s_long[3]) - (s_long[0] + s_long[1])) / (2.0 * mass)
    lat = c[:, 3] + c[:, 4]
    m_front = base.half_track_front * float(lat[1] - lat[0])
    m_rear = base.half_track_rear * float(lat[3] - lat[2])
    moment = m_front + m_rear
    q, nq = quiet_loads(tables, susp)
    return StaticReport(
        wheel_loads=(float(c0[0]), float(c0[1]), float(c0[2]), float(c0[3])),
        front_axle=front,
        rear_axle=rear,
        mass=mass,
        lf=wheelbase * rear / total,
        cg_height=h,
        load_height=moment / mass,
        roll_share_front=m_front / moment if moment != 0.0 else float("nan"),
        quiet_loads=q,
        quiet_rows=nq,
    )
