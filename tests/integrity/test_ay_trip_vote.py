"""The ay-trip vote of the sensors' cross-checks (``crosscheck.check_sensors``): when ay's own
check newly trips against the gyro and ay agrees with the wheels' yaw rate (``gyrovote.outvoted`` at
G_GYRO_LIMIT), the gyro is taken out instead of ay.

No run of the CLI reaches this path: in a steady turn the steady-turn vote, with its tighter
limit, takes the gyro out first. Here ``check_sensors`` is driven cycle by cycle, compiled as the
ECU runs it, where that vote is suspended: a turn unwinding under braking (|dr/dt| beyond
EVIDENCE_DRDT), vehicle 1's parameters (a calibrated roll gradient), noise-free kinematic inputs,
a gyro offset ramped in. The braking's share of the gyro's own limit (0.6 (a / g - 0.4)) lets
the offset e through its own check; ay against the gyro trips, and the wheels decide:
    ay reads r v          ay agrees with the wheels: the gyro is out, u's yaw rate := the
                          wheels', ay is not flagged
    ay reads (r + 2 e) v  ay agrees with neither (off the wheels twice as far as the gyro):
                          no majority, ay is flagged (its own check) and the gyro stays in
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vecu.ecu.observer import slots as ob
from vecu.ecu.observer.ekf_params import P_K_GRAV, P_KS_ROLL_GRAD
from vecu.ecu.observer.params import P_EF, P_ER, P_G, P_LF, P_LR, P_RR, load_params
from vecu.ecu.runtime.crosscheck import OUT_AY, OUT_GYRO, XF_AY, XF_GYRO, check_sensors
from vecu.ecu.runtime.gyrovote import VOTE_SHARE
from vecu.ecu.runtime.integrity_slots import I_AYR, I_DRDT, I_GF, I_GR
from vecu.ecu.runtime.residual import DT
from vecu.ecu.runtime.slots import C_CYCLES, C_XFLAGS, G_GYRO_LIMIT, new_config, new_counters
from vecu.ecu.runtime.steering import EVIDENCE_DRDT

V0 = 22.0  # [m/s] at the start ...
AX = -6.0  # [m/s^2] ... braking throughout
R0 = 0.28  # [rad/s] the yaw rate at the start ...
R_RATE = -0.15  # [rad/s^2] ... unwinding (beyond EVIDENCE_DRDT: no steady-turn vote)
GYRO_OFS = -0.15  # [rad/s] the gyro's offset (8.6 deg/s) ...
ONSET = 50  # [cycles] ... from this cycle on, ramped in over
RAMP = 20  # [cycles] (no step for ``steps`` to hold, nor a spike)
CYCLES = 200
G = ob.X_INTEG


@dataclass
class Cycle:
    out: int  # the A_OUT bits check_sensors returned
    flags: int  # C_XFLAGS after the cycle
    r: float  # [rad/s] the true yaw rate (the wheels' noise-free)
    gyro: float  # [rad/s] the gyro's reading ...
    ay: float  # [m/s^2] ... and ay's, as they came
    u_r: float  # [rad/s] u's yaw rate ...
    u_ay: float  # [m/s^2] ... and ay after the cycle (a substitute where one is out)
    drdt: float  # [rad/s^2] |dr/dt| the cycle judged with (the rate as the last cycle left it)
    a_w: float  # [rad/s] the vote's residuals after the cycle: gyro - wheels, ...
    b_v: float  # [rad/s] ... ay / (tilt v) - gyro
    v: float  # [m/s]


def _drive(ay_ofs_share: float, cfg: np.ndarray | None = None) -> list[Cycle]:
    """The module docstring's manoeuvre; ay reads (r - ay_ofs_share GYRO_OFS ramp) v (with the
    roll's gravity the IMU reads: tilt)."""
    p = load_params("cr_vehicle1").to_array()
    tilt = 1.0 + p[P_G] * p[P_KS_ROLL_GRAD] * p[P_K_GRAV]
    wb = p[P_LF] + p[P_LR]
    cfg = new_config() if cfg is None else cfg
    c = new_counters()
    x = np.zeros(ob.N_X)
    slips = np.zeros(4)
    cycles = []
    for k in range(CYCLES):
        t = k * DT
        v, r = V0 + AX * t, R0 + R_RATE * t
        ramp = min(max(k - ONSET + 1, 0) / RAMP, 1.0)
        d = wb * r / v
        u = np.zeros(ob.N_U)
        speeds = (
            v - p[P_EF] * r * math.cos(d), v + p[P_EF] * r * math.cos(d),
            v - p[P_ER] * r, v + p[P_ER] * r,
        )  # fmt: skip
        for w in range(4):
            u[ob.OMEGA + w] = speeds[w] / p[P_RR + w]
        u[ob.DELTA] = u[ob.DELTA + 1] = d
        u[ob.YAW_RATE] = r + GYRO_OFS * ramp
        u[ob.AY] = tilt * (r - ay_ofs_share * GYRO_OFS * ramp) * v
        u[ob.AX] = AX
        gyro, ay, drdt = u[ob.YAW_RATE], u[ob.AY], abs(x[G + I_DRDT])
        out = int(check_sensors(u, x, p, c, cfg, slips, False))
        a_w = 0.5 * (x[G + I_GF] + x[G + I_GR])
        cycles.append(
            Cycle(out, int(c[C_XFLAGS]), r, gyro, ay, u[ob.YAW_RATE], u[ob.AY], drdt, a_w,
                  x[G + I_AYR] / v, v)
        )  # fmt: skip
        c[C_CYCLES] += 1
    return cycles


def _first_flagged(cycles: list[Cycle]) -> int:
    hit = [k for k, cy in enumerate(cycles) if cy.flags & (XF_GYRO | XF_AY)]
    assert hit, "neither the gyro nor ay was flagged"
    assert hit[0] > ONSET + RAMP, "flagged before the offset was in"
    return hit[0]


def test_ay_tripping_where_it_agrees_with_the_wheels_takes_the_gyro_out():
    cycles = _drive(0.0)
    k = _first_flagged(cycles)
    cy = cycles[k]
    assert cy.drdt >= EVIDENCE_DRDT, "steady: the steady-turn vote could have named the gyro"
    assert cy.flags & XF_GYRO and cy.out & (1 << OUT_GYRO), "the gyro is out"
    assert not cy.flags & XF_AY and not cy.out & (1 << OUT_AY), "ay is not flagged"
    assert abs(cy.u_r - cy.r) < 1e-9 and abs(cy.gyro - cy.r) > 0.1, "u's yaw rate: the wheels'"
    assert cy.u_ay == cy.ay, "ay is not substituted"
    # the vote's premise a cycle before: the gyro off the wheels, ay off the gyro as far, and
    # ay with the wheels; ay's residual then restarts from the wheels' yaw rate
    pre, lim = cycles[k - 1], new_config()[G_GYRO_LIMIT]
    assert abs(pre.a_w) > lim and abs(pre.b_v) > lim
    assert abs(pre.b_v + pre.a_w) < VOTE_SHARE * abs(pre.a_w)
    assert abs(cy.b_v) < 1e-9
    for later in cycles[k:]:  # and so it stays to the end of the braking
        assert later.flags & XF_GYRO and not later.flags & XF_AY


def test_ay_tripping_where_it_agrees_with_neither_is_flagged_and_the_gyro_stays_in():
    cycles = _drive(-2.0)
    k = _first_flagged(cycles)
    cy = cycles[k]
    assert cy.flags & XF_AY and cy.out & (1 << OUT_AY), "ay is flagged"
    assert not cy.flags & XF_GYRO and not cy.out & (1 << OUT_GYRO), "the gyro stays in"
    assert cy.u_r == cy.gyro, "u's yaw rate is the gyro's"
    # the vote was asked and only ay's agreement with the wheels was missing
    lim = new_config()[G_GYRO_LIMIT]
    assert abs(cy.a_w) > lim and abs(cy.b_v) > lim
    assert abs(cy.b_v + cy.a_w) >= VOTE_SHARE * abs(cy.a_w)
    for later in cycles[k:]:
        assert later.flags & XF_AY and not later.flags & XF_GYRO


def test_without_the_votes_premise_ay_is_blamed():
    """The same drive with G_GYRO_LIMIT beyond the gap between the gyro and the wheels (it only
    widens the gyro's own limit): the vote does not hold, and ay, which agrees with the wheels,
    is flagged in the gyro's place: what the first test's vote prevents."""
    limit = 0.2  # [rad/s]
    cycles = _drive(0.0, new_config(G_GYRO_LIMIT=limit))
    cy = cycles[_first_flagged(cycles)]
    assert max(abs(later.a_w) for later in cycles) < limit
    assert cy.flags & XF_AY and not cy.flags & XF_GYRO
