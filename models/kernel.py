"""Pack a ``Vehicle`` dataclass tree into the flat NamedTuple the compiled physics functions take.

Numba-compiled functions never see dataclasses; they take ``VehicleKernel``: floats, ints, and
per-axle pairs ``(front, rear)`` indexed 0 = front, 1 = rear. The pairs are tuples, not arrays, on
purpose: every read of an array field out of the tuple is a reference-count increment/decrement
(an atomic instruction) in the compiled code, and with the physics inlined into the solver loops
those took half the accel kernel's time (2.4 ms -> 1.5 ms per run). Only the OCV table, read once
per step, stays an array.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from models.jit import py_func
from models.params import Axle, Motor, PowerLimitMode, SplitStrategy, Vehicle

POINT_MASS, BICYCLE, TWO_TRACK = 0, 1, 2
MODEL_CODES = {"point_mass": POINT_MASS, "bicycle": BICYCLE, "two_track": TWO_TRACK}
PL_NONE, PL_MECH, PL_ELEC = 0, 1, 2
_PL_CODES = {PowerLimitMode.none: PL_NONE, PowerLimitMode.mechanical: PL_MECH,
             PowerLimitMode.electrical: PL_ELEC}


class VehicleKernel(NamedTuple):
    mass_kg: float
    cg_height_m: float
    wheelbase_m: float
    track_f_m: float
    track_r_m: float
    swd: float
    lltd_front: float
    c_rr: float
    radius_m: float
    mu_long: float
    mu_lat: float
    load_sens: float
    ref_load_n: float
    log_ref_load: float  # log(ref_load_n): the load sensitivity's shared term (models/tire.py)
    c_df: float
    c_d: float
    area_m2: float
    cp: float
    rho: float
    # per axle [front, rear]
    driven: tuple[float, float]
    ideal: tuple[float, float]  # driven with no motor model: always rides the traction limit
    n_motors: tuple[float, float]
    gear: tuple[float, float]
    eta_trans: tuple[float, float]
    kt: tuple[float, float]
    i_max: tuple[float, float]
    p_max: tuple[float, float]  # 0: no power cap
    ke: tuple[float, float]
    r_cu: tuple[float, float]  # loss resistance: copper loss I^2 R
    r_bemf: tuple[float, float]  # back-EMF limit I <= (V_dc - ke w) / r_bemf
    i0: tuple[float, float]
    eta_inv: tuple[float, float]
    w_max: tuple[float, float]
    flux_weak: tuple[float, float]
    t_f: tuple[float, float]  # friction torque [Nm]: shaft T = Kt I - t_f when turning
    p0: tuple[float, float]  # inverter constant loss [W] per motor while the drive is enabled
    # --- pulse current (models/current_budget.py): continuous level [A] and I²t budget [A² s]
    i_cont: tuple[float, float]  # = i_max when the motor has no continuous_current_a
    i2t_budget: tuple[float, float]  # (I_pk² - I_c²) t_pk; inf: the peak is unlimited in time
    # accumulator
    has_acc: bool
    n_series: float
    r_pack: float
    capacity_c: float  # pack capacity [C]
    ocv_soc: np.ndarray
    ocv_cell: np.ndarray
    soc0: float
    soc_min: float
    i_charge_max: float  # pack charge-current limit [A] (inf: none)
    # power limit
    pl_mode: int
    pl_w: float
    split_opt: bool
    regen: bool
    regen_min_v: float  # no regeneration below this speed [m/s]


def pack(v: Vehicle) -> VehicleKernel:
    """Flatten a validated Vehicle for the compiled kernels."""
    def pair(fn: Callable[[Axle], float]) -> tuple[float, float]:
        """(front, rear) of fn(axle)."""
        return float(fn(v.front)), float(fn(v.rear))

    def per_axle(fn: Callable[[Motor], float], default: float = 0.0) -> tuple[float, float]:
        """(front, rear) of fn(motor) on a driven axle with a motor model, else ``default``."""
        def one(a: Axle) -> float:
            return float(fn(a.motor)) if (a.driven and a.motor is not None) else float(default)
        return one(v.front), one(v.rear)

    acc = v.accumulator
    lltd = (1.0 - v.swd) if v.lltd_front is None else v.lltd_front
    return VehicleKernel(
        mass_kg=float(v.mass_kg), cg_height_m=float(v.cg_height_m), wheelbase_m=float(v.wheelbase_m),
        track_f_m=float(v.track_front_m), track_r_m=float(v.track_rear_m), swd=float(v.swd),
        lltd_front=float(lltd), c_rr=float(v.rolling_resistance), radius_m=float(v.tire_radius_m),
        mu_long=float(v.mu_long), mu_lat=float(v.mu_lat), load_sens=float(v.load_sensitivity),
        ref_load_n=float(v.reference_load_n), log_ref_load=math.log(float(v.reference_load_n)),
        c_df=float(v.c_df), c_d=float(v.c_d),
        area_m2=float(v.frontal_area_m2), cp=float(v.cp), rho=float(v.air_density_kgpm3),
        driven=pair(lambda a: float(a.driven)),
        ideal=pair(lambda a: float(a.driven and a.motor is None)),
        n_motors=pair(lambda a: float(a.motors)),
        gear=pair(lambda a: float(a.gear_ratio)),
        eta_trans=pair(lambda a: float(a.transmission_efficiency)),
        kt=per_axle(lambda m: m.kt_nm_per_a, 1.0),
        i_max=per_axle(lambda m: m.phase_current_limit_a),
        p_max=per_axle(lambda m: m.peak_power_w or 0.0),
        ke=per_axle(lambda m: m.ke, 1.0),
        r_cu=per_axle(lambda m: m.copper_loss_resistance_ohm),
        r_bemf=per_axle(lambda m: m.r_back_emf_ohm),
        i0=per_axle(lambda m: m.no_load_current_a),
        eta_inv=per_axle(lambda m: m.inverter_efficiency, 1.0),
        w_max=per_axle(lambda m: m.max_speed_rpm * math.pi / 30.0, math.inf),
        flux_weak=per_axle(lambda m: float(m.flux_weakening)),
        t_f=per_axle(lambda m: m.friction_torque_nm),
        p0=per_axle(lambda m: m.inverter_constant_loss_w),
        i_cont=per_axle(_continuous_a),
        i2t_budget=per_axle(_i2t_budget_a2s, math.inf),
        has_acc=acc is not None,
        n_series=float(acc.cells_series) if acc else 0.0,
        r_pack=float(acc.resistance_ohm) if acc else 0.0,
        capacity_c=float(acc.capacity_ah * 3600.0) if acc else 0.0,
        ocv_soc=np.asarray(acc.ocv_soc if acc else [0.0, 1.0], dtype=np.float64),
        ocv_cell=np.asarray(acc.ocv_v if acc else [0.0, 0.0], dtype=np.float64),
        soc0=float(acc.initial_soc) if acc else 1.0,
        soc_min=float(acc.min_soc) if acc else 0.0,
        i_charge_max=float(acc.max_charge_current_a) if acc else math.inf,
        pl_mode=_PL_CODES[v.power_limit.mode],
        pl_w=float(v.power_limit.effective_limit_w),
        split_opt=v.power_limit.split == SplitStrategy.optimal,
        regen=bool(v.regen_enabled),
        regen_min_v=float(v.regen_min_speed_mps),
    )


# --- pulse current: the I²t budget's kernel fields (models/current_budget.py)
def _continuous_a(m: Motor) -> float:
    return m.phase_current_limit_a if m.continuous_current_a is None else m.continuous_current_a


def _i2t_budget_a2s(m: Motor) -> float:
    from models.current_budget import budget_a2s  # imports models.drive, which imports this

    if m.peak_current_duration_s is None or m.continuous_current_a is None:
        return math.inf
    return float(py_func(budget_a2s)(m.phase_current_limit_a, m.continuous_current_a,
                                     m.peak_current_duration_s))
