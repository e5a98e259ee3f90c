"""A variation of the plant's vehicle: the car of one Monte Carlo draw (campaigns, ``--vary``).

The car varies, the ECU keeps its calibration: a ``Variation`` changes only the plant's
vehicle parameters, never the observer's (``ecu/observer/params``). Every field is a factor
on the nominal value (1.0 = the vehicle as shipped):

    mass            sprung mass and the sprung inertias (multi-body: ``m_s``, ``I_Phi_s``,
                    ``I_y_s``, ``I_z``, ``I_xz_s``, then ``m = m_s + m_uf + m_ur``; two-track:
                    ``mass`` and ``izz``): a load carried in the body
    cg_height       the CG height (multi-body: ``h_s`` and ``h_cg``; two-track: ``cg_height``)
    friction        the road's peak friction (multi-body Magic Formula: ``p_dx1``, ``p_dy1``;
                    two-track Burckhardt: ``c1`` and ``c3``, which scale mu(s) as a whole)
    tire_stiffness  the tires' slip stiffness (multi-body: ``p_kx1``, ``p_ky1``; two-track:
                    Burckhardt ``c2``, the initial slope over the peak)

``variation_from({"mass": 1.05})`` builds one (``tools.cli.vary`` parses ``--vary``);
``key()`` is hashable (the multi-body model caches its settled start state per vehicle).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

from vecu.common.errors import ConfigError

FACTOR_RANGE = (0.2, 5.0)  # [-] a factor outside this is a typo, not a car


@dataclass(frozen=True)
class Variation:
    """Factors on the nominal plant vehicle (see the module docstring)."""

    mass: float = 1.0
    cg_height: float = 1.0
    friction: float = 1.0
    tire_stiffness: float = 1.0

    def __post_init__(self) -> None:
        lo, hi = FACTOR_RANGE
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
                raise ConfigError(f"vary {f.name} = {v!r} must be a factor in [{lo}, {hi}]")

    @property
    def nominal(self) -> bool:
        return self == Variation()

    def key(self) -> tuple[float, ...]:
        return dataclasses.astuple(self)

    def apply_mb(self, p):
        """A varied copy of the CommonRoad parameter object ``p`` (``p`` is left alone)."""
        if self.nominal:
            return p
        q = copy.deepcopy(p)
        for name in ("m_s", "I_Phi_s", "I_y_s", "I_z", "I_xz_s"):
            setattr(q, name, getattr(p, name) * self.mass)
        q.m = q.m_s + p.m_uf + p.m_ur
        q.h_s = p.h_s * self.cg_height
        q.h_cg = p.h_cg * self.cg_height
        q.tire.p_dx1 = p.tire.p_dx1 * self.friction
        q.tire.p_dy1 = p.tire.p_dy1 * self.friction
        q.tire.p_kx1 = p.tire.p_kx1 * self.tire_stiffness
        q.tire.p_ky1 = p.tire.p_ky1 * self.tire_stiffness
        return q

    def apply_twotrack(self, p):
        """A varied copy of ``plant.models.twotrack_params.TwoTrackParams`` ``p``."""
        if self.nominal:
            return p

        def wheels(vals: tuple[float, ...], f: float) -> tuple[float, ...]:
            return tuple(v * f for v in vals)

        return dataclasses.replace(
            p,
            mass=p.mass * self.mass,
            izz=p.izz * self.mass,
            cg_height=p.cg_height * self.cg_height,
            c1=wheels(p.c1, self.friction),
            c3=wheels(p.c3, self.friction),
            c2=wheels(p.c2, self.tire_stiffness),
        )


KEYS = tuple(f.name for f in dataclasses.fields(Variation))


def variation_from(values: dict[str, float]) -> Variation:
    """A ``Variation`` from ``{field: factor}`` (unknown keys: ``ConfigError``)."""
    for k in values:
        if k not in KEYS:
            raise ConfigError(f"unknown plant variation {k!r}; valid: {', '.join(KEYS)}")
    return Variation(**{k: float(v) for k, v in values.items()})
