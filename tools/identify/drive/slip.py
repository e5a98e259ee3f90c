"""Slip stiffness per load and brake balance from the axles' slips under braking and drive.

Symbols: v_f, v_r the mean linear speeds of the front (times cos delta) and rear wheels
[m/s], a = ax_m - b_x - g k_p F(ax_m) the IMU's kinematic acceleration [m/s^2] (offset and
pitch from ``tilt``), Fz_f = F_f0 - M h a / L, Fz_r = F_r0 + M h a / L the axle loads of
the prior load model [N], K_x the slip stiffness per unit load [1/unit slip], b the front
share of the brake force. Rows: straight (|r V| < ``AY_MAX``). Linear tires (small slips):
Fx_axle = K_x Fz_axle kappa_axle.

Drive (FWD or RWD; the sheet's layout): the other axle rolls free, so kappa = v_driven /
v_free - 1 needs no speed reference, and the driven axle carries M a:
    K_x = sum(F^2) / sum(F u),  F = M a, u = Fz_driven kappa         (rows a > ``A_MIN``)
Braking (every wheel slips): the speed comes from the IMU, integrated over each braking
event and pulled onto the wheels' speed where the event starts and ends (``PAD`` rows of
free rolling either side; the drift between is taken as linear); then kappa_f, kappa_r and
    K_x = sum(F^2) / sum(F u),  u = Fz_f kappa_f + Fz_r kappa_r,
    b   = sum(Fz_f kappa_f) / sum(u)                                  (rows a < -``A_MIN``)
(u, the slip, carries the ABS noise and F = M a hardly any: the slope of u on F, inverted,
is not biased low by that noise as the slope of F on u would be.) The uncertainty of K_x is
the scatter of the per-row ratios over the square root of the independent rows
(``EFFECTIVE`` rows each); b's the same. The estimates need ``MIN_ROWS``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tools.identify.drive.kinematics import Prepared
from tools.identify.drive.priors import static_loads
from tools.identify.drive.sheet import G, Sheet
from tools.identify.drive.source import CYCLE_S
from tools.identify.drive.tilt import TiltFit
from tools.identify.filters import filtered

A_MIN = 0.8  # [m/s^2]
AY_MAX = 1.0  # [m/s^2] |r V| below: straight (combined slip would lower the stiffness)
PAD = 30  # [cycles] free rolling either side of a braking event (anchors)
MIN_ROWS = 40
EFFECTIVE = 10  # [cycles]


@dataclass(frozen=True)
class Estimate:
    value: float | None
    sigma: float
    rows: int


@dataclass(frozen=True)
class SlipFit:
    drive: Estimate  # K_x from the driven axle
    brake: Estimate  # K_x from braking
    balance: Estimate  # brake_balance_front
    max_decel: float  # [m/s^2] the drive's hardest braking (95th percentile of -a)
    max_accel: float  # [m/s^2]

    @property
    def stiffness_x(self) -> Estimate:
        """The rows-weighted mean of the drive and brake estimates."""
        got = [e for e in (self.drive, self.brake) if e.value is not None]
        if not got:
            return Estimate(None, float("nan"), 0)
        w = np.array([1.0 / max(e.sigma, 1e-6) ** 2 for e in got])
        v = float(np.sum(w * [e.value for e in got]) / w.sum())
        return Estimate(v, float(1.0 / np.sqrt(w.sum())), sum(e.rows for e in got))


def kinematic_ax(p: Prepared, tilt: TiltFit) -> np.ndarray:
    """[m/s^2] a of the module docstring."""
    pt = tilt.pitch
    g = G if tilt.imu_gravity else 0.0
    ax = p.ax - pt.offset
    return ax - g * pt.gradient * filtered(ax, pt.frequency, pt.damping)


def _events(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _estimate(num_rows: np.ndarray, den_rows: np.ndarray) -> Estimate:
    """sum(num) / sum(den) with its scatter-based uncertainty."""
    n = int(num_rows.size)
    if n < MIN_ROWS or float(np.sum(den_rows)) == 0.0:
        return Estimate(None, float("nan"), n)
    v = float(np.sum(num_rows) / np.sum(den_rows))
    ratio = num_rows / np.where(den_rows == 0, np.nan, den_rows)
    ok = np.isfinite(ratio)
    spread = float(np.std(ratio[ok] * den_rows[ok] / np.mean(den_rows[ok]))) if ok.any() else 0.0
    return Estimate(v, spread / np.sqrt(max(n / EFFECTIVE, 1.0)), n)


def fit_slip(preps: Sequence[Prepared], sheet: Sheet, tilt: TiltFit) -> SlipFit:
    """K_x and b (module docstring)."""
    st = static_loads(sheet)
    f0, r0 = st[0] + st[1], st[2] + st[3]
    mh_l = sheet.mass * sheet.cg_height / sheet.wheelbase
    dr_num, dr_den, br_num, br_den, bal_num, bal_den = [], [], [], [], [], []
    decel, accel = [], []
    for p in preps:
        a = kinematic_ax(p, tilt)
        c = np.cos(p.delta)
        vf = (p.v[:, 0] + p.v[:, 1]) * c / 2.0
        vr = (p.v[:, 2] + p.v[:, 3]) / 2.0
        fzf, fzr = f0 - mh_l * a, r0 + mh_l * a
        decel.append(-a[p.ok])
        accel.append(a[p.ok])
        straight = p.ok & (np.abs(p.r * p.speed) < AY_MAX)
        drive = straight & (a > A_MIN) & (vf > 0) & (vr > 0)
        if sheet.drive in ("RWD", "FWD"):
            if sheet.drive == "RWD":
                u = fzr * (vr / np.where(vf > 0, vf, np.nan) - 1.0)
            else:
                u = fzf * (vf / np.where(vr > 0, vr, np.nan) - 1.0)
            f = sheet.mass * a
            dr_num.append((f * f)[drive])
            dr_den.append((f * u)[drive])
        for i0, i1 in _events(straight & (a < -A_MIN)):
            s0, s1 = max(i0 - PAD, 0), min(i1 + PAD, a.size - 1)
            if not (p.ok[s0] and p.ok[s1]):
                continue
            vint = p.speed[s0] + np.concatenate([[0.0], np.cumsum(a[s0:s1]) * CYCLE_S])
            drift = (p.speed[s1] - vint[-1]) * np.linspace(0.0, 1.0, vint.size)
            vref = vint + drift
            sl = slice(i0, i1)
            ref = vref[i0 - s0 : i1 - s0]
            kf, kr = vf[sl] / ref - 1.0, vr[sl] / ref - 1.0
            u = fzf[sl] * kf + fzr[sl] * kr
            f = sheet.mass * a[sl]
            br_num.append(f * f)
            br_den.append(f * u)
            bal_num.append(fzf[sl] * kf)
            bal_den.append(u)
    cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)  # noqa: E731
    drive_est = _estimate(cat(dr_num), cat(dr_den))
    brake_est = _estimate(cat(br_num), cat(br_den))
    balance = _estimate(cat(bal_num), cat(bal_den))
    if balance.value is not None:
        balance = Estimate(float(np.clip(balance.value, 0.0, 1.0)), balance.sigma, balance.rows)
    d, acc = cat(decel), cat(accel)
    return SlipFit(
        drive=drive_est,
        brake=brake_est,
        balance=balance,
        max_decel=float(np.percentile(d, 95)) if d.size else 0.0,
        max_accel=float(np.percentile(acc, 95)) if acc.size else 0.0,
    )
