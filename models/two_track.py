"""Step 3 of the guide: the two-track model, lateral load transfer per axle.

Normal loads from ``models.load_transfer.corner_loads`` with a_y; the lateral force each axle must
carry in a steady turn follows from the yaw-moment balance, F_y,front = m a_y (1 - swd),
F_y,rear = m a_y swd, and is shared by the axle's two tires in proportion to their lateral
capacity (equal utilisation). The longitudinal force left is the traction ellipse's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from models.jit import FloatArray, jit_inline
from models.load_transfer import corner_loads
from models.tire import ellipse_remaining_fx_n, load_sensitive_force_n

if TYPE_CHECKING:
    from models.kernel import VehicleKernel


@jit_inline
def two_track_loads(p: VehicleKernel, downforce_n: float, ax_mps2: float, ay_mps2: float,
                    out_fz: FloatArray) -> int:
    """Fill out_fz[4] [N]; return lifted-wheel count."""
    return corner_loads(p.mass_kg, p.cg_height_m, p.wheelbase_m, p.track_f_m, p.track_r_m, p.swd,
                        p.lltd_front, downforce_n, p.cp, ax_mps2, ay_mps2, out_fz)


@jit_inline
def longitudinal_capacity(p: VehicleKernel, fz: FloatArray, ay_mps2: float, out_fx_cap: FloatArray,
                          out_fy: FloatArray, front_share: float) -> float:
    """Longitudinal grip [N] left per tire while carrying the turn's lateral force, of which the
    front axle carries ``front_share`` (steady state: the static 1 − swd for the bicycle and the
    two-track; 0.5 for the point mass, whose one lumped contact is shared equally).

    Returns the lateral utilisation of the most utilised axle (> 1: the turn cannot be held).
    """
    worst = 0.0
    for k in range(4):  # mu(Fz) F_z for both directions share the load-sensitivity factor
        if k % 2 == 1 and fz[k] == fz[k - 1]:  # equal loads across the axle: one exp/log
            out_fx_cap[k] = out_fx_cap[k - 1]
        else:
            out_fx_cap[k] = load_sensitive_force_n(fz[k], p.log_ref_load, p.load_sens)
    if ay_mps2 == 0.0:
        for k in range(4):
            out_fy[k] = 0.0
            out_fx_cap[k] *= p.mu_long
        return 0.0
    for axle in range(2):
        share = front_share if axle == 0 else 1.0 - front_share
        fy_req = abs(p.mass_kg * ay_mps2 * share)
        i, j = 2 * axle, 2 * axle + 1
        cap = p.mu_lat * (out_fx_cap[i] + out_fx_cap[j])
        util = fy_req / cap if cap > 0.0 else (0.0 if fy_req == 0.0 else 1e9)
        worst = max(worst, util)
        for k in (i, j):
            fymax = p.mu_lat * out_fx_cap[k]
            fy = fymax * min(util, 1.0)
            out_fy[k] = fy
            fxmax = p.mu_long * out_fx_cap[k]
            out_fx_cap[k] = ellipse_remaining_fx_n(fxmax, fy, fymax) if util < 1.0 else 0.0
    return worst
