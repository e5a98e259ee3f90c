"""Slip stiffness per load and brake balance from the axles' slips under braking and drive.

Symbols: v_f, v_r the mean linear speeds of the front (times cos delta) and rear wheels
[m/s], a = ax_m - b_x - g k_p F(ax_m) the IMU's kinematic acceleration [m/s^2] (offset and
pitch from ``tilt``), Fz_f = F_f0 - M h a / L, Fz_r = F_r0 + M h a / L the axle loads of
the prior load model [N], K_x the slip stiffness per unit load [1/unit slip], b the front
share of the brake force. Rows: straight (|r V| < ``AY_MAX``). Linear tires (small slips):
Fx_axle = K_x Fz_axle kappa_axle.

Drive (FWD or RWD; the sheet's layout): the other axle rolls free, so kappa = v_driven /
v_free - 1 needs no speed reference, and the driven axle carries M a:
    K_x = sum(F^2) / sum(F u),  F = M a, u = Fz_driven kappa   (rows A_MIN < a < A_LINEAR)
Braking (every wheel slips): the speed comes from the IMU, integrated over each braking
event and pulled onto the wheels' speed where the event starts and ends (``PAD`` rows of
free rolling either side; the drift between is taken as linear); then kappa_f, kappa_r and
    K_x = sum(F^2) / sum(F u),  u = Fz_f kappa_f + Fz_r kappa_r,
    b   = sum(Fz_f kappa_f) / sum(u)                    (rows A_MIN < -a < ``A_LINEAR``)
(u, the slip, carries the ABS noise and F = M a hardly any: the slope of u on F, inverted,
is not biased low by that noise as the slope of F on u would be.) The uncertainty of K_x is
the scatter of the per-row ratios over the square root of the independent rows
(``EFFECTIVE`` rows each); b's the same. The estimates need ``MIN_ROWS``. ``axle_rows``
gives every row beyond ``A_MIN``, also the firmer ones, which ``curve`` fits the tire's
curve on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vecu.tools.identify.drive.kinematics import Prepared
from vecu.tools.identify.drive.priors import static_loads
from vecu.tools.identify.drive.sheet import G, Sheet
from vecu.tools.identify.drive.source import CYCLE_S
from vecu.tools.identify.drive.tilt import TiltFit
from vecu.tools.identify.filters import filtered

A_MIN = 0.8  # [m/s^2]
# [m/s^2] |a| below which the slip fits take a row: a passenger tire's force is within ~3 %
# of linear in its slip up to about a third of its friction peak (about 0.3 g on dry asphalt)
A_LINEAR = 3.0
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


@dataclass(frozen=True)
class AxleRows:
    """The drive's straight rows beyond ``A_MIN`` that the slip fits and the tire curve
    (``curve``) read, all (n,): braking rows (every wheel slips) and drive rows (the driven
    axle against the free one; FWD and RWD only)."""

    brake_kf: np.ndarray  # [-] front axle's slip against the IMU's speed reference
    brake_kr: np.ndarray  # [-] rear axle's
    brake_fzf: np.ndarray  # [N] axle loads of the prior load model
    brake_fzr: np.ndarray
    brake_a: np.ndarray  # [m/s^2] a (< 0): both axles' force is M a
    drive_kappa: np.ndarray  # [-] driven axle's slip against the free axle
    drive_fz: np.ndarray  # [N] driven axle's load
    drive_a: np.ndarray  # [m/s^2] a (> 0): the driven axle's force is M a
    mass: float  # [kg] the sheet's M
    max_decel: float  # [m/s^2] the drive's hardest braking (95th percentile of -a)
    max_accel: float  # [m/s^2]


def axle_rows(preps: Sequence[Prepared], sheet: Sheet, tilt: TiltFit) -> AxleRows:
    """Every braking and drive row of the drives (module docstring's symbols)."""
    st = static_loads(sheet)
    f0, r0 = st[0] + st[1], st[2] + st[3]
    mh_l = sheet.mass * sheet.cg_height / sheet.wheelbase
    age = tilt.abs_age if tilt.abs_age is not None else 0.0
    keys = ("kf", "kr", "fzf", "fzr", "ba", "dk", "dfz", "da", "dec", "acc")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    for p in preps:
        a = kinematic_ax(p, tilt)
        c = np.cos(p.delta)
        vf = (p.v[:, 0] + p.v[:, 1]) * c / 2.0
        vr = (p.v[:, 2] + p.v[:, 3]) / 2.0
        fzf, fzr = f0 - mh_l * a, r0 + mh_l * a
        parts["dec"].append(-a[p.ok])
        parts["acc"].append(a[p.ok])
        straight = p.ok & (np.abs(p.r * p.speed) < AY_MAX)
        drive = straight & (a > A_MIN) & (vf > 0) & (vr > 0)
        if sheet.drive in ("RWD", "FWD"):
            if sheet.drive == "RWD":
                kappa, fz = vr / np.where(vf > 0, vf, np.nan) - 1.0, fzr
            else:
                kappa, fz = vf / np.where(vr > 0, vr, np.nan) - 1.0, fzf
            parts["dk"].append(kappa[drive])
            parts["dfz"].append(fz[drive])
            parts["da"].append(a[drive])
        for i0, i1 in _events(straight & (a < -A_MIN)):
            s0, s1 = max(i0 - PAD, 0), min(i1 + PAD, a.size - 1)
            if not (p.ok[s0] and p.ok[s1]):
                continue
            vint = p.speed[s0] + np.concatenate([[0.0], np.cumsum(a[s0:s1]) * CYCLE_S])
            drift = (p.speed[s1] - vint[-1]) * np.linspace(0.0, 1.0, vint.size)
            # the reference at the instant the ABS speeds were measured: ``abs_age`` earlier
            ref = (vint + drift)[i0 - s0 : i1 - s0] - a[i0:i1] * age
            sl = slice(i0, i1)
            parts["kf"].append(vf[sl] / ref - 1.0)
            parts["kr"].append(vr[sl] / ref - 1.0)
            parts["fzf"].append(fzf[sl])
            parts["fzr"].append(fzr[sl])
            parts["ba"].append(a[sl])
    cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}
    d, acc = cat["dec"], cat["acc"]
    return AxleRows(
        brake_kf=cat["kf"], brake_kr=cat["kr"], brake_fzf=cat["fzf"], brake_fzr=cat["fzr"],
        brake_a=cat["ba"], drive_kappa=cat["dk"], drive_fz=cat["dfz"], drive_a=cat["da"],
        mass=sheet.mass,
        max_decel=float(np.percentile(d, 95)) if d.size else 0.0,
        max_accel=float(np.percentile(acc, 95)) if acc.size else 0.0,
    )  # fmt: skip


def fit_slip(rows: AxleRows) -> SlipFit:
    """K_x and b (module docstring), on the rows within the tires' linear range
    (|a| < ``A_LINEAR``): beyond it the slip grows faster than the force, and a linear fit
    there would read a lower stiffness (the tire curve, ``curve``, takes those rows)."""
    drive = np.abs(rows.drive_a) < A_LINEAR
    brake = np.abs(rows.brake_a) < A_LINEAR
    f = rows.mass * rows.drive_a[drive]
    u_drive = rows.drive_fz[drive] * rows.drive_kappa[drive]
    fb = rows.mass * rows.brake_a[brake]
    uf = rows.brake_fzf[brake] * rows.brake_kf[brake]
    u = uf + rows.brake_fzr[brake] * rows.brake_kr[brake]
    drive_est = _estimate(f * f, f * u_drive)
    brake_est = _estimate(fb * fb, fb * u)
    balance = _estimate(uf, u)
    if balance.value is not None:
        balance = Estimate(float(np.clip(balance.value, 0.0, 1.0)), balance.sigma, balance.rows)
    return SlipFit(
        drive=drive_est,
        brake=brake_est,
        balance=balance,
        max_decel=rows.max_decel,
        max_accel=rows.max_accel,
    )
