"""Time-domain straight-line solver (guide, Steps 1-3 acceleration event).

Semi-implicit (symplectic) Euler, dt = 1e-3 s by default:
    v_i = v_{i-1} + a_{i-1} dt,   x_i = x_{i-1} + v_i dt.
At each step the quasi-steady-state longitudinal load transfer is solved as a = F(a) / m (guide,
Step 2) by secant iteration from an extrapolated guess, to |F(a)/m - a| <= tol (1e-6 m/s^2 moves
the 75 m finish by micrometres), at most ``max_iter`` evaluations; a step that does not converge is
counted and reported, never looped on.
The pack's terminal voltage (sag under load, V = OCV - I R) limits the motors' back-EMF speed and
itself depends on the current they draw: each step solves the two together (false position on V, to
0.02 V), so the car settles on its no-load speed instead of chattering around it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from models.accumulator import ocv_v
from models.aero import downforce_n, drag_n
from models.current_budget import allowed_current_a, axle_current_a, budget_step
from models.drive import (
    FX,
    FZ,
    GRIP,
    I_PHASE,
    LIM_POWER,
    LIMIT,
    MOTOR,
    N_WORK_ROWS,
    P_DC,
    P_LOSS,
    T_MOTOR,
    W_MOTOR,
    motor_states,
)
from models.jit import FloatArray, jit, jit_loop
from models.kernel import MODEL_CODES, pack
from models.params import G_MPS2, Vehicle
from models.solvers.quasi_static import max_accel

if TYPE_CHECKING:
    from models.kernel import VehicleKernel

SCALAR_COLUMNS = ["time_s", "distance_m", "speed_mps", "accel_mps2", "drag_n", "downforce_n",
                  "rolling_n", "power_limited", "power_scale", "lt_iterations", "lifted_wheels",
                  "p_mech_w", "p_terminal_w", "p_cells_w", "p_pack_loss_w", "p_motor_loss_w",
                  "pack_voltage_v", "pack_current_a", "soc", "ocv_v",
                  # pulse current (models/current_budget.py): the step's phase-current limit per
                  # axle [A] and the I²t budget used at the step's start [A² s]
                  "phase_current_limit_front_a", "phase_current_limit_rear_a",
                  "i2t_used_front_a2s", "i2t_used_rear_a2s"]
TIRE_BLOCKS = [("fz_n", FZ), ("fx_n", FX), ("fx_grip_n", GRIP), ("fx_motor_n", MOTOR),
               ("limit", LIMIT), ("motor_speed_radps", W_MOTOR), ("motor_torque_nm", T_MOTOR),
               ("phase_current_a", I_PHASE), ("p_motor_loss_w", P_LOSS), ("p_dc_w", P_DC)]
TIRES = ("fl", "fr", "rl", "rr")
N_SCALAR = len(SCALAR_COLUMNS)
N_COLS = N_SCALAR + 4 * len(TIRE_BLOCKS)
_BLOCK_ROWS = np.array([row for _, row in TIRE_BLOCKS], dtype=np.int64)
LIMIT_NAMES = {0: "grip", 1: "motor", 2: "power", 3: "undriven"}


class SimulationError(RuntimeError):
    """The event could not be completed (e.g. the car never reaches the finish)."""


@jit
def accel_kernel(p: VehicleKernel, model: int, dt: float, distance_m: float, tol: float,
                 max_iter: int, v_tol: float, v_iter: int, e0_f: float, e0_r: float,
                 out: FloatArray) -> tuple[int, int]:
    """Integrate from rest to distance_m; fills rows of out, returns (rows, nonconverged).
    e0_f, e0_r: I²t budget used at the start [A² s] (models/current_budget.py; 0: cold)."""
    return _accel_loop(p, model, dt, distance_m, tol, max_iter, v_tol, v_iter, e0_f, e0_r, out,
                       np.zeros((N_WORK_ROWS, 4)))


@jit_loop
def _accel_loop(p: VehicleKernel, model: int, dt: float, distance_m: float, tol: float,
                max_iter: int, v_tol: float, v_iter: int, e0_f: float, e0_r: float,
                out: FloatArray, w: FloatArray) -> tuple[int, int]:
    """``accel_kernel``'s time loop, without reference counting (``jit_loop``); w: the work
    array (``models.drive``)."""
    n_max = out.shape[0]
    v = 0.0
    x = 0.0
    a = 0.0
    a_prev = 0.0
    soc = p.soc0
    elec = p.has_acc and (p.ideal[0] + p.ideal[1] < p.driven[0] + p.driven[1])
    ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc) if p.has_acc else 1e9
    v_dc = ocv
    v_last = ocv
    bad = 0
    # pulse current: the I²t state per axle and whether any axle has a finite budget
    e_f, e_r = e0_f, e0_r
    budgeted = p.i2t_budget[0] < math.inf or p.i2t_budget[1] < math.inf
    for i in range(n_max):
        guess = 2.0 * a - a_prev if i > 1 else a
        a_prev = a
        i_lim_f = allowed_current_a(p.i_max[0], p.i_cont[0], p.i2t_budget[0], e_f, dt)
        i_lim_r = allowed_current_a(p.i_max[1], p.i_cont[1], p.i2t_budget[1], e_r, dt)
        a, its, ok, k, cur, vt = max_accel(p, model, v, 0.0, 0.0, elec, ocv, v_dc, guess, tol,
                                           max_iter, v_tol, v_iter, i_lim_f, i_lim_r, w)
        if not ok:
            bad += 1
        if budgeted and not elec:
            motor_states(p, v, 0.0, w)  # the phase currents that load the budget
        for t in range(4):
            if k < 1.0 - 1e-12 and w[LIMIT, t] < 3.0:
                w[LIMIT, t] = LIM_POWER
        p_dc = 0.0
        if elec:
            for t in range(4):
                p_dc += w[P_DC, t]
        fz_total = 0.0
        p_mech = 0.0
        p_loss = 0.0
        for t in range(4):
            fz_total += w[FZ, t]
            p_mech += w[FX, t] * v
            p_loss += w[P_LOSS, t]
        row = out[i]
        row[0] = i * dt
        row[1] = x
        row[2] = v
        row[3] = a
        row[4] = drag_n(p.rho, p.c_d, p.area_m2, v)
        row[5] = downforce_n(p.rho, p.c_df, p.area_m2, v)
        row[6] = p.c_rr * fz_total
        row[7] = 1.0 if k < 1.0 - 1e-12 else 0.0
        row[8] = k
        row[9] = its
        row[10] = 0.0
        for t in range(4):
            if w[FZ, t] <= 0.0:
                row[10] += 1.0
        row[11] = p_mech
        row[12] = p_dc
        row[13] = ocv * cur
        row[14] = cur * cur * p.r_pack
        row[15] = p_loss
        row[16] = ocv - cur * p.r_pack if elec else math.nan
        row[17] = cur
        row[18] = soc
        row[19] = ocv if elec else math.nan
        row[20] = i_lim_f
        row[21] = i_lim_r
        row[22] = e_f
        row[23] = e_r
        col = N_SCALAR
        for b in range(_BLOCK_ROWS.shape[0]):
            for t in range(4):
                row[col] = w[_BLOCK_ROWS[b], t]
                col += 1
        if x >= distance_m:
            return i + 1, bad
        # next state (semi-implicit Euler)
        if budgeted:
            e_f = budget_step(e_f, axle_current_a(p, 0, w), p.i_cont[0], p.i2t_budget[0], dt)
            e_r = budget_step(e_r, axle_current_a(p, 1, w), p.i_cont[1], p.i2t_budget[1], dt)
        if elec:
            soc -= cur * dt / p.capacity_c
            ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc)
            # the next step's voltage solve starts from a linear extrapolation
            v_dc = 2.0 * vt - v_last if i > 0 else vt
            v_last = vt
        v = v + a * dt
        x = x + v * dt
    return n_max, bad


@dataclass
class AccelResult:
    """Trace of a straight-line run; ``columns`` maps names to arrays (per tire ``_fl`` ...)."""

    columns: dict[str, np.ndarray]
    dt_s: float
    distance_m: float
    model: str
    finish_time_s: float
    finish_speed_mps: float
    nonconverged_steps: int
    has_electrical: bool

    def __getitem__(self, key: str) -> np.ndarray:
        return self.columns[key]


def finish_crossing(trace: np.ndarray, distance_m: float, dt_s: float) -> tuple[float, float]:
    """Time [s] and speed [m/s] at the finish line, interpolated linearly between the last two
    rows of a kernel trace (its last row is the first at or past distance_m)."""
    j = trace.shape[0] - 1
    if j == 0:
        return 0.0, 0.0
    x0, x1 = trace[j - 1, 1], trace[j, 1]
    frac = (distance_m - x0) / (x1 - x0)
    return (float(trace[j - 1, 0] + frac * dt_s),
            float(trace[j - 1, 2] + frac * (trace[j, 2] - trace[j - 1, 2])))


def column_names() -> list[str]:
    names = list(SCALAR_COLUMNS)
    for block, _ in TIRE_BLOCKS:
        names += [f"{block}_{t}" for t in TIRES]
    return names


def run_accel(vehicle: Vehicle, distance_m: float = 75.0, dt_s: float = 1e-3,
              model: str = "two_track", max_time_s: float = 30.0, tol_mps2: float = 1e-6,
              max_iter: int = 100,
              i2t_used_a2s: tuple[float, float] = (0.0, 0.0)) -> AccelResult:
    """Run a standing-start straight of ``distance_m`` with the guide's time-domain scheme.

    ``i2t_used_a2s``: the motor controllers' I²t budget already used at the start, (front, rear)
    [A² s] (``models/current_budget.py``; 0: cold). Each step's phase-current limit is the
    largest current the budget allows over the step (columns ``phase_current_limit_*_a``)."""
    if model not in MODEL_CODES:
        raise ValueError(f"model = {model!r}: expected one of {sorted(MODEL_CODES)}")
    if not (dt_s > 0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s = {dt_s}: expected a finite step > 0")
    if not distance_m > 0:
        raise ValueError(f"distance_m = {distance_m}: expected > 0")
    p = pack(vehicle.validate())
    n_max = int(math.ceil(max_time_s / dt_s)) + 2
    out = np.empty((n_max, N_COLS))
    rows, bad = accel_kernel(p, MODEL_CODES[model], float(dt_s), float(distance_m),
                             float(tol_mps2), int(max_iter), 0.02, 20,
                             float(i2t_used_a2s[0]), float(i2t_used_a2s[1]), out)
    out = out[:rows]
    x = out[:, 1]
    if x[-1] < distance_m:
        raise SimulationError(
            f"vehicle {vehicle.name!r} covered only {x[-1]:.2f} m of {distance_m} m in "
            f"{max_time_s} s (speed {out[-1, 2]:.2f} m/s): check its powertrain and grip")
    t_fin, v_fin = finish_crossing(out, distance_m, dt_s)
    cols = {name: out[:, c] for c, name in enumerate(column_names())}  # views of one buffer
    return AccelResult(columns=cols, dt_s=dt_s, distance_m=distance_m, model=model,
                       finish_time_s=t_fin, finish_speed_mps=v_fin,
                       nonconverged_steps=int(bad),
                       has_electrical=bool(p.has_acc and vehicle.has_motors))


__all__ = ["run_accel", "AccelResult", "SimulationError", "column_names", "TIRES", "G_MPS2"]
