"""Parameters of the compiled multi-body model: CommonRoad's parameter object as one flat array.

``pack_mb_params(p)`` reads a ``vehiclemodels`` parameter object (``parameters_vehicle1..3``,
after ``plant.variation.Variation.apply_mb``) once, at construction, into a float64 vector
whose slots are the ``P_*`` constants below; the kernels of ``plant.models.mb_eqs`` index it.

Per-axle quantities take two consecutive slots, front then rear (``P_HALF_T + axle``), so that
one loop over the wheels serves both axles. Derived constants (inverse masses, the yaw/roll
inertia couplings, static spring loads) are computed here with exactly the arithmetic the
package does inline, so the compiled model evaluates the same floating-point expressions.

Units (SI, the package's): masses [kg], inertias [kg m^2], lengths [m], spring rates [N/m],
damper rates [N s/m], torsion stiffness [N m/rad], compliance [m/N], angles [rad], rates
[rad/s]; the Magic Formula coefficients are dimensionless (``vehiclemodels.utils.tireParameters``).
"""

from __future__ import annotations

import numpy as np

G = 9.81  # [m/s^2] the package's gravity constant

# ---- body -------------------------------------------------------------------------------------
P_M = 0  # [kg] total mass
P_M_S = 1  # [kg] sprung mass
P_A = 2  # [m] sprung-mass CG to front axle
P_B = 3  # [m] sprung-mass CG to rear axle
P_H_S = 4  # [m] sprung-mass CG height
P_R_W = 5  # [m] effective wheel radius
P_K_ZT = 6  # [N/m] vertical tire stiffness
P_K_LT = 7  # [m/N] lateral tire/suspension compliance
P_K_RAS = 8  # [N/m] lateral spring rate of the compliant pin joint
P_K_RAD = 9  # [N s/m] damping rate of the compliant pin joint
P_HS_RW = 10  # [m] h_s - R_w
P_INV_M = 11  # [1/kg] 1 / m
P_INV_M_S = 12  # [1/kg] 1 / m_s
P_INV_I_Y_S = 13  # [1/(kg m^2)] 1 / I_y_s (pitch)
P_INV_I_Y_W = 14  # [1/(kg m^2)] 1 / I_y_w (wheel spin)
P_C_YAW = 15  # [1/(kg m^2)] 1 / (I_z - I_xz^2 / I_Phi_s)
P_C_YAW_XZ = 16  # [-] I_xz / I_Phi_s
P_C_ROLL = 17  # [1/(kg m^2)] 1 / (I_Phi_s - I_xz^2 / I_z)
P_C_ROLL_XZ = 18  # [-] I_xz / I_z
P_LWB = 19  # [m] wheelbase a + b (kinematic branch)
# ---- steering (``p.steering``) ------------------------------------------------------------------
P_STEER_MIN = 20  # [rad] steering angle limits
P_STEER_MAX = 21
P_STEER_V_MIN = 22  # [rad/s] steering velocity limits
P_STEER_V_MAX = 23
# ---- per axle, two slots each (front, rear) ----------------------------------------------------
P_HALF_T = 24  # [m] half track T/2
P_T = 26  # [m] track T
P_LEVER = 28  # [m] axle position along x: +a front, -b rear
P_K_S = 30  # [N/m] suspension spring rate
P_K_SD = 32  # [N s/m] suspension damping rate
P_K_TS = 34  # [N m/rad] auxiliary torsion roll stiffness
P_D = 36  # [rad/m] camber per suspension travel (D_f, D_r)
P_E = 38  # [rad/m^2] quadratic camber term (E_f, E_r)
P_HRA_RW = 40  # [m] roll-axis height minus wheel radius, h_ra - R_w
P_F_STATIC = 42  # [N] static spring load per wheel m_s g b / (2 (a + b)) | m_s g a / (...)
P_INV_M_U = 44  # [1/kg] 1 / m_u (unsprung mass)
P_INV_I_U = 46  # [1/(kg m^2)] 1 / I_u (unsprung roll inertia)
# ---- numerics ------------------------------------------------------------------------------------
P_TWO = 48  # [-] 2.0, the exponent of ``mb_eqs.square`` (a value, so that LLVM keeps the pow call)
# ---- Magic Formula (``p.tire``), the package's names --------------------------------------------
TIRE_KEYS = (
    "p_cx1", "p_dx1", "p_dx3", "p_ex1", "p_kx1", "p_hx1", "p_vx1",
    "r_bx1", "r_bx2", "r_cx1", "r_ex1", "r_hx1",
    "p_cy1", "p_dy1", "p_dy3", "p_ey1", "p_ky1", "p_hy1", "p_hy3", "p_vy1", "p_vy3",
    "r_by1", "r_by2", "r_by3", "r_cy1", "r_ey1", "r_hy1",
    "r_vy1", "r_vy3", "r_vy4", "r_vy5", "r_vy6",
)  # fmt: skip
P_TIRE = 49
(P_PCX1, P_PDX1, P_PDX3, P_PEX1, P_PKX1, P_PHX1, P_PVX1,
 P_RBX1, P_RBX2, P_RCX1, P_REX1, P_RHX1,
 P_PCY1, P_PDY1, P_PDY3, P_PEY1, P_PKY1, P_PHY1, P_PHY3, P_PVY1, P_PVY3,
 P_RBY1, P_RBY2, P_RBY3, P_RCY1, P_REY1, P_RHY1,
 P_RVY1, P_RVY3, P_RVY4, P_RVY5, P_RVY6) = range(P_TIRE, P_TIRE + len(TIRE_KEYS))  # fmt: skip
N_P = P_TIRE + len(TIRE_KEYS)


def pack_mb_params(p) -> np.ndarray:
    """The ``P_*`` vector of CommonRoad parameter object ``p`` (read once; ``p`` unchanged)."""
    v = np.full(N_P, np.nan)
    v[P_M], v[P_M_S], v[P_A], v[P_B], v[P_H_S] = p.m, p.m_s, p.a, p.b, p.h_s
    v[P_R_W], v[P_K_ZT], v[P_K_LT] = p.R_w, p.K_zt, p.K_lt
    v[P_K_RAS], v[P_K_RAD] = p.K_ras, p.K_rad
    v[P_HS_RW] = p.h_s - p.R_w
    v[P_INV_M] = 1 / p.m
    v[P_INV_M_S] = 1 / p.m_s
    v[P_INV_I_Y_S] = 1 / p.I_y_s
    v[P_INV_I_Y_W] = 1 / p.I_y_w
    v[P_C_YAW] = 1 / (p.I_z - (p.I_xz_s) ** 2 / p.I_Phi_s)
    v[P_C_YAW_XZ] = p.I_xz_s / p.I_Phi_s
    v[P_C_ROLL] = 1 / (p.I_Phi_s - (p.I_xz_s) ** 2 / p.I_z)
    v[P_C_ROLL_XZ] = p.I_xz_s / p.I_z
    v[P_LWB] = p.a + p.b
    v[P_TWO] = 2.0
    st = p.steering
    v[P_STEER_MIN], v[P_STEER_MAX], v[P_STEER_V_MIN], v[P_STEER_V_MAX] = (
        st.min,
        st.max,
        st.v_min,
        st.v_max,
    )
    axles = (
        (P_HALF_T, 0.5 * p.T_f, 0.5 * p.T_r),
        (P_T, p.T_f, p.T_r),
        (P_LEVER, p.a, -p.b),
        (P_K_S, p.K_sf, p.K_sr),
        (P_K_SD, p.K_sdf, p.K_sdr),
        (P_K_TS, p.K_tsf, p.K_tsr),
        (P_D, p.D_f, p.D_r),
        (P_E, p.E_f, p.E_r),
        (P_HRA_RW, p.h_raf - p.R_w, p.h_rar - p.R_w),
        (P_F_STATIC, p.m_s * G * p.b / (2 * (p.a + p.b)), p.m_s * G * p.a / (2 * (p.a + p.b))),
        (P_INV_M_U, 1 / p.m_uf, 1 / p.m_ur),
        (P_INV_I_U, 1 / p.I_uf, 1 / p.I_ur),
    )
    for slot, front, rear in axles:
        v[slot], v[slot + 1] = front, rear
    for i, key in enumerate(TIRE_KEYS):
        v[P_TIRE + i] = getattr(p.tire, key)
    if not np.isfinite(v).all():  # a slot left unset or a parameter missing
        raise ValueError(
            f"multi-body parameters incomplete: slots {np.flatnonzero(~np.isfinite(v))}"
        )
    return v
