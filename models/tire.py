"""Tire friction with normal-load sensitivity and the traction ellipse.

Load sensitivity (power law, monotone force for 0 <= s < 1):

    mu(F_z) = mu_ref * (F_z / F_z,ref) ** (-s)        F_max = mu(F_z) * F_z

so doubling the load lowers mu by the factor 2**-s (s = 0.2: -13 %), the degressive behaviour of
FSAE tire test data, and the force F_max grows like F_z ** (1 - s), never falling with load.
s = 0 is the guide's constant coefficient (Step 1).

Traction ellipse (guide, Step 3):  (F_x / F_x,max)^2 + (F_y / F_y,max)^2 = 1.
"""

import math

from models.jit import jit_inline


@jit_inline
def friction_force_n(mu_ref: float, fz_n: float, ref_load_n: float, sensitivity: float) -> float:
    """Peak friction force [N] of one tire at normal load fz_n [N] (0 for a lifted wheel)."""
    return mu_ref * load_sensitive_force_n(fz_n, math.log(ref_load_n), sensitivity)


@jit_inline
def load_sensitive_force_n(fz_n: float, log_ref_load: float, sensitivity: float) -> float:
    """F_z (F_z / F_z,ref) ** -s [N] (the peak force at mu_ref = 1) from log(F_z,ref) [log N]:
    written F_z exp(-s (log F_z - log F_z,ref)), one log and one exp instead of ``pow`` (≈ 30 %
    cheaper; within a few 1e-16 of it, docs/performance.md). 0 for a lifted wheel."""
    if fz_n <= 0.0:
        return 0.0
    if sensitivity == 0.0:
        return fz_n
    force: float = fz_n * math.exp(-sensitivity * (math.log(fz_n) - log_ref_load))
    return force


@jit_inline
def ellipse_remaining_fx_n(fx_max_n: float, fy_n: float, fy_max_n: float) -> float:
    """Longitudinal force [N] still available while the tire carries lateral force fy_n [N]."""
    if fy_max_n <= 0.0:
        return 0.0
    r = fy_n / fy_max_n
    rem = 1.0 - r * r
    if rem <= 0.0:
        return 0.0
    return fx_max_n * math.sqrt(rem)
