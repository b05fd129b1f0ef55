"""Aerodynamic forces (guide, Step 1 Part B and Step 2).

F_downforce = 1/2 rho A_f C_df v^2, split (1 - cp) front / cp rear;
F_drag      = 1/2 rho A_f C_d  v^2.
"""

from models.jit import jit_inline


@jit_inline
def downforce_n(rho_kgpm3, c_df, area_m2, speed_mps):
    """Total downforce [N] at speed [m/s]."""
    return 0.5 * rho_kgpm3 * area_m2 * c_df * speed_mps * speed_mps


@jit_inline
def drag_n(rho_kgpm3, c_d, area_m2, speed_mps):
    """Aerodynamic drag [N] at speed [m/s]."""
    return 0.5 * rho_kgpm3 * area_m2 * c_d * speed_mps * speed_mps
