"""Distance-domain quasi-steady-state lap solver (guide, Step 3: the two-track autocross model).

What it assumes (and so what it cannot show): the car is always in a quasi-steady state on the
driven line of the track (no transients of suspension, yaw or tire relaxation), the driver uses all
of the grip or the drive (never less, except where a later corner forces braking), braking is by
friction brakes on all four tires with an ideal balance (each at its grip), lateral load transfer per
axle follows ``lltd_front``, and the pack's SOC is frozen within one pass of the speed profile
(it is integrated exactly in the energy pass).

1. Cornering limit v_corner(kappa): the highest speed at which the two-track model carries the
   turn's lateral force m v^2 kappa (downforce, lateral load transfer, load sensitivity) *and*
   still has the drive force to hold the speed against drag and rolling resistance (traction
   ellipse). Tabulated over |kappa| (log grid) by bisection, interpolated log-log.
2. Backward pass: v_{i-1}^2 = v_i^2 + 2 d_i ds with d_i the largest braking deceleration,
   capped at v_corner: the fastest a node can be passed and every corner ahead still made.
3. Forward pass: v_{i+1}^2 = v_i^2 + 2 a_i ds with a_i the largest acceleration at node i
   (``quasi_static.max_accel``: load transfer, ellipse, motors, power limits, pack sag), capped by
   the backward pass, so every segment of the result is drivable (taking min(forward, backward)
   of two independent passes would ask for more than the car has where they cross). Closed laps
   start both passes at the slowest corner's apex, where v = v_corner.
4. An energy pass then walks the profile in order: the tractive force
   the profile needs, F = m a + drag + rolling + m g sin(grade), is shared among the driven tires in
   proportion to what each can give (the guide's rule; with ``split=optimal`` front/rear with the
   least DC power, ``torque_split.optimal_axle_scales_at_force``) and turned into motor currents,
   losses, DC power, pack current, voltage and SOC (coulomb counting). With ``regen_enabled`` the braking
   force is shared the same way among the motors (the friction brakes take what they cannot),
   above ``regen_min_speed_mps`` (FSAE EV.3.3.3: none below 5 km/h) and within the pack's charge
   current limit (``accumulator.cell_max_charge_current_a`` x N_p, ``drive.regen_charge_scale``).

Size (~700 lines, over the ~500 guideline): one solver. The compiled backward, forward and
energy passes share inlined helpers and the node layout; the Python driver around them (profile
reuse across laps, the I²t current-limit fixed point, the result object) is the part that could
move out. The corner table is cached per (vehicle, model, voltage, size): ``_corner_table``.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from models.accumulator import ocv_v, pack_current_a
from models.aero import downforce_n, drag_n
from models.current_budget import allowed_current_a, axle_current_a, budget_step, limit_drive_current
from models.drive import (
    FX,
    FY,
    FZ,
    GRIP,
    I_PHASE,
    MOTOR,
    N_WORK_ROWS,
    P_DC,
    P_LOSS,
    T_MOTOR,
    W_MOTOR,
    grip_capacity,
    motor_caps,
    motor_states,
    regen_charge_scale,
)
from models.jit import FloatArray, jit, jit_inline, jit_loop
from models.kernel import MODEL_CODES, VehicleKernel, pack
from models.params import G_MPS2, Vehicle
from models.road_load import resistance_n, road_load_n
from models.solvers.quasi_static import max_accel, max_decel
from models.torque_split import optimal_axle_scales_at_force
from models.track import Track

TIRES = ("fl", "fr", "rl", "rr")
SCALAR_COLUMNS = ["distance_m", "time_s", "lap", "curvature_1pm", "grade_rad", "speed_mps",
                  "v_corner_mps", "accel_long_mps2", "accel_lat_mps2", "drag_n", "downforce_n",
                  "tractive_force_n", "brake_force_n", "p_mech_w", "p_terminal_w", "p_cells_w",
                  "p_pack_loss_w", "p_motor_loss_w", "pack_voltage_v", "pack_current_a", "soc",
                  "ocv_v", "energy_terminal_wh", "energy_cells_wh", "drive_deficit_n",
                  # pulse current (models/current_budget.py): the node's phase-current limit per
                  # axle [A] and the I²t budget used at the node [A² s]
                  "phase_current_limit_front_a", "phase_current_limit_rear_a",
                  "i2t_used_front_a2s", "i2t_used_rear_a2s"]
TIRE_BLOCKS = [("fz_n", FZ), ("fx_n", FX), ("fy_n", FY), ("fx_grip_n", GRIP),
               ("fx_motor_n", MOTOR), ("motor_speed_radps", W_MOTOR),
               ("motor_torque_nm", T_MOTOR), ("phase_current_a", I_PHASE),
               ("p_motor_loss_w", P_LOSS), ("p_dc_w", P_DC)]
N_SCALAR = len(SCALAR_COLUMNS)
N_COLS = N_SCALAR + 4 * len(TIRE_BLOCKS)
_BLOCK_ROWS = np.array([row for _, row in TIRE_BLOCKS], dtype=np.int64)
KAPPA_MIN_1PM = 1e-4  # below this a node is a straight for the cornering limit (R > 10 km)
V_CEILING_MPS = 150.0


class LapError(ValueError):
    """The lap cannot be driven with these settings (the message says why)."""


# speed_profile's outputs: speed, cornering limit [m/s], non-converged solves, tire forces [N],
# full-throttle flag per node
_Profile = tuple[FloatArray, FloatArray, int, FloatArray, FloatArray]


@jit_inline
def _corner_feasible(p: VehicleKernel, model: int, v: float, kappa: float, v_dc: float,
                     w: FloatArray) -> bool:
    """Can the car hold speed v on curvature kappa (lateral grip, and drive left for drag)?"""
    ay = v * v * kappa
    util = grip_capacity(p, model, v, 0.0, ay, w)
    if util >= 1.0:
        return False
    motor_caps(p, v, kappa, v_dc, w)
    avail = 0.0
    fz_total = 0.0
    for i in range(4):
        fz_total += w[FZ, i]
        if p.driven[i // 2] != 0.0:
            avail += min(w[GRIP, i], w[MOTOR, i])
    return avail >= resistance_n(drag_n(p.rho, p.c_d, p.area_m2, v), p.c_rr, fz_total)


@jit
def corner_speed_table(p: VehicleKernel, model: int, kappas: FloatArray, v_dc: float,
                       out_v: FloatArray) -> None:
    """Cornering-limited speed [m/s] for each |kappa| in kappas (bisection to 1e-4 m/s)."""
    _corner_table_loop(p, model, kappas, v_dc, out_v, np.zeros((N_WORK_ROWS, 4)))


@jit_loop
def _corner_table_loop(p: VehicleKernel, model: int, kappas: FloatArray, v_dc: float,
                       out_v: FloatArray, w: FloatArray) -> None:
    """``corner_speed_table``'s bisections, without reference counting (``jit_loop``)."""
    # one call site of _corner_feasible (numba inlines it once): step -1 probes the ceiling,
    # steps 0-59 bisect, the same evaluations in the same order as a probe then a bisection
    for j in range(kappas.shape[0]):
        k = kappas[j]
        lo, hi = 0.0, V_CEILING_MPS
        above = False  # feasible at the ceiling: no cornering limit
        for step in range(-1, 60):
            mid = hi if step < 0 else 0.5 * (lo + hi)
            feasible = _corner_feasible(p, model, mid, k, v_dc, w)
            if step < 0:
                if feasible:
                    above = True
                    break
                continue
            if feasible:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-4:
                break
        out_v[j] = math.inf if above else lo


@jit_inline
def _interp_corner(tab_logk: FloatArray, tab_logv: FloatArray, kappa: float) -> float:
    k = abs(kappa)
    if k < KAPPA_MIN_1PM:
        return math.inf
    x = math.log(k)
    n = tab_logk.shape[0]
    if x >= tab_logk[n - 1]:
        return math.exp(tab_logv[n - 1])
    j = int((x - tab_logk[0]) / (tab_logk[1] - tab_logk[0]))
    j = min(max(j, 0), n - 2)
    f = (x - tab_logk[j]) / (tab_logk[j + 1] - tab_logk[j])
    lv = tab_logv[j] + f * (tab_logv[j + 1] - tab_logv[j])
    return math.exp(lv)


@jit_loop
def forward_pass(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                 closed: bool, i0: int, v0: float, cap: FloatArray, vc: FloatArray,
                 soc_start: float, elec: bool, tol: float, max_iter: int, v_tol: float, v_iter: int,
                 stop_at_cap: bool, ilim: FloatArray, v_out: FloatArray, fx_out: FloatArray,
                 full_out: FloatArray, w: FloatArray) -> tuple[int, int]:
    """Forward pass from node i0 at speed v0: v_{i+1}^2 = v_i^2 + 2 a_i ds with the largest
    acceleration a_i, capped by cap[i+1]. Counts the charge its solves draw (from soc_start) for
    the OCV limiting the motors. Nodes where the car must brake harder than it coasts, or holds a
    steady cornering limit, need no solve. With stop_at_cap the pass ends where it first reaches
    the cap (a standing start merging into the flying lap). ilim[i] = (front, rear) phase-current
    limit [A] at node i (the pulse-current budget; p.i_max where it does not bind). Returns (non-converged solves, index
    of the first node not written: n if it ran through)."""
    n = kappa.shape[0]
    steps = n if closed else n - 1
    bad = 0
    v_out[i0] = v0
    a = 0.0
    soc = soc_start
    ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc) if elec else 1e9
    v_dc = ocv
    m = p.mass_kg
    for j in range(steps):
        i = (i0 + j) % n
        nx = (i + 1) % n
        v = v_out[i]
        vb = cap[nx]
        coast = (drag_n(p.rho, p.c_d, p.area_m2, v) + p.c_rr * m * G_MPS2) / m \
            + G_MPS2 * math.sin(grade[i])
        if (vb * vb - v * v) / (2.0 * ds) < -coast - 1.0 or (vb == v and v == vc[i]):
            # braking zone or steady at the cornering limit: the next speed is the cap
            for q in range(4):
                fx_out[i, q] = 0.0
            full_out[i] = 0.0
            if stop_at_cap:
                return bad, nx
            v_out[nx] = vb if not (closed and j == steps - 1) else min(v_out[nx], vb)
            continue
        a, its, ok, k, cur, vt = max_accel(p, model, v, v * v * kappa[i], kappa[i], elec,
                                           ocv, v_dc, a, tol, max_iter, v_tol, v_iter,
                                           ilim[i, 0], ilim[i, 1], w)
        if not ok:
            bad += 1
        a_net = a - G_MPS2 * math.sin(grade[i])
        v2 = v * v + 2.0 * a_net * ds
        vn = math.sqrt(v2) if v2 > 0.0 else 0.0
        if elec:
            vv = v + min(vn, vb)
            soc -= cur * (2.0 * ds / vv if vv > 0.0 else 0.0) / p.capacity_c
            ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc)
            v_dc = vt
        for q in range(4):
            fx_out[i, q] = w[FX, q]
        full_out[i] = 1.0 if vn <= vb else 0.0
        if stop_at_cap and vn >= vb:
            full_out[i] = 0.0
            return bad, nx
        vn = min(vn, vb)
        if closed and j == steps - 1:
            if vn < v_out[nx]:
                v_out[nx] = vn
            else:
                full_out[i] = 0.0
        else:
            v_out[nx] = vn
    return bad, n


@jit
def standing_profile(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                     v_fly: FloatArray, vc: FloatArray, fx_fly: FloatArray, full_fly: FloatArray,
                     soc_start: float, elec: bool, tol: float, max_iter: int, v_tol: float,
                     v_iter: int, ilim: FloatArray, v_out: FloatArray, fx_out: FloatArray,
                     full_out: FloatArray) -> tuple[int, int]:
    """A closed lap from rest at the line: forward from 0 m/s, capped by the flying lap's profile
    (which already brakes for everything ahead), until it merges into it; the flying lap's
    speeds and forces from there on. Returns (non-converged solves, merge node)."""
    return _standing_loop(p, model, kappa, grade, ds, v_fly, vc, fx_fly, full_fly, soc_start, elec,
                          tol, max_iter, v_tol, v_iter, ilim, v_out, fx_out, full_out,
                          np.zeros((N_WORK_ROWS, 4)))


@jit_loop
def _standing_loop(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                   v_fly: FloatArray, vc: FloatArray, fx_fly: FloatArray, full_fly: FloatArray,
                   soc_start: float, elec: bool, tol: float, max_iter: int, v_tol: float,
                   v_iter: int, ilim: FloatArray, v_out: FloatArray, fx_out: FloatArray,
                   full_out: FloatArray, w: FloatArray) -> tuple[int, int]:
    """``standing_profile`` without reference counting (``jit_loop``)."""
    n = kappa.shape[0]
    for i in range(n):
        v_out[i] = v_fly[i]
        full_out[i] = full_fly[i]
        for q in range(4):
            fx_out[i, q] = fx_fly[i, q]
    # bool()/int(): plain (not literal) argument types, so both passes call the one compiled
    # forward_pass (with literal constants numba would compile it again for this call site)
    return forward_pass(p, model, kappa, grade, ds, bool(False), int(0), 0.0,  # noqa: UP018
                        v_fly, vc, soc_start, elec, tol, max_iter, v_tol, v_iter,
                        bool(True), ilim, v_out, fx_out, full_out, w)  # noqa: UP018


@jit
def speed_profile(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                  closed: bool, v_start: float, tab_logk: FloatArray, tab_logv: FloatArray,
                  soc_start: float, elec: bool, tol: float, max_iter: int, v_tol: float,
                  v_iter: int, ilim: FloatArray, v_out: FloatArray, vc_out: FloatArray,
                  fx_out: FloatArray, full_out: FloatArray) -> int:
    """Fill v_out (speed at each node) and vc_out (cornering limit). The forward pass counts the
    charge its own full-throttle solves draw (from soc_start at its first node) for the OCV that
    limits the motors; the energy pass then integrates SOC exactly. fx_out[i] holds the tire
    forces of node i's full-throttle solve and full_out[i] = 1 where the profile follows it (the
    energy pass reuses those forces: they are what the limits allowed). Nodes where the car must
    brake harder than it coasts, or holds a steady cornering limit, need no acceleration solve.
    Returns non-converged load-transfer solves. Open tracks start at v_start and end free."""
    w = np.zeros((N_WORK_ROWS, 4))
    bwd = np.empty(kappa.shape[0])
    bad, i0 = _backward_loop(p, model, kappa, grade, ds, closed, tab_logk, tab_logv, tol, max_iter,
                             vc_out, bwd, w)
    return _forward_loop(p, model, kappa, grade, ds, closed, v_start, i0, bad, bwd, vc_out,
                         soc_start, elec, tol, max_iter, v_tol, v_iter, ilim, v_out, fx_out,
                         full_out, w)


@jit
def forward_profile(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                    closed: bool, v_start: float, i0: int, bad_backward: int, bwd: FloatArray,
                    vc: FloatArray, soc_start: float, elec: bool, tol: float, max_iter: int,
                    v_tol: float, v_iter: int, ilim: FloatArray, v_out: FloatArray,
                    fx_out: FloatArray, full_out: FloatArray) -> int:
    """``speed_profile``'s forward pass alone, from a backward pass computed before
    (``backward_profile``: its speeds bwd, cornering limits vc, start node i0 and non-converged
    solves). The same profile as ``speed_profile``: the backward pass depends on neither the
    state of charge nor the current limits, so an endurance's profiles can share one."""
    return _forward_loop(p, model, kappa, grade, ds, closed, v_start, i0, bad_backward, bwd, vc,
                         soc_start, elec, tol, max_iter, v_tol, v_iter, ilim, v_out, fx_out,
                         full_out, np.zeros((N_WORK_ROWS, 4)))


@jit
def backward_profile(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                     closed: bool, tab_logk: FloatArray, tab_logv: FloatArray, tol: float,
                     max_iter: int, vc_out: FloatArray, bwd_out: FloatArray) -> tuple[int, int]:
    """``speed_profile``'s cornering limits (vc_out) and backward pass (bwd_out: the highest speed
    at each node from which every corner ahead can still be made). Returns (non-converged
    braking solves, the node the passes start at)."""
    return _backward_loop(p, model, kappa, grade, ds, closed, tab_logk, tab_logv, tol, max_iter,
                          vc_out, bwd_out, np.zeros((N_WORK_ROWS, 4)))


@jit_loop
def _backward_loop(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                   closed: bool, tab_logk: FloatArray, tab_logv: FloatArray, tol: float,
                   max_iter: int, vc_out: FloatArray, bwd: FloatArray,
                   w: FloatArray) -> tuple[int, int]:
    """``backward_profile`` without reference counting (``jit_loop``); w: the work array."""
    n = kappa.shape[0]
    for i in range(n):
        vc_out[i] = _interp_corner(tab_logk, tab_logv, kappa[i])
    if closed:
        i0 = 0
        for i in range(n):
            if vc_out[i] < vc_out[i0]:
                i0 = i
        if not math.isfinite(vc_out[i0]):
            i0 = 0
    else:
        i0 = 0
    bad = 0
    steps = n if closed else n - 1
    # backward first: the highest speed at each node from which every corner ahead can still be
    # made; then forward, capped by it, so every segment of the result is drivable both ways
    if closed:
        bwd[i0] = vc_out[i0]
        start = i0
    else:
        bwd[n - 1] = vc_out[n - 1]
        start = n - 1
    d = 0.0
    for j in range(steps):
        i = (start - j) % n
        pv = (i - 1) % n
        v = min(bwd[i], V_CEILING_MPS)
        d, its, ok = max_decel(p, model, v, v * v * kappa[i], d, tol, max_iter, w)
        if not ok:
            bad += 1
        d_net = d + G_MPS2 * math.sin(grade[pv])
        v2 = v * v + 2.0 * d_net * ds
        vp = math.sqrt(v2) if v2 > 0.0 else 0.0
        vp = min(vp, vc_out[pv])
        if closed and j == steps - 1:
            bwd[pv] = min(bwd[pv], vp)
        else:
            bwd[pv] = vp
    return bad, i0


@jit_loop
def _forward_loop(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                  closed: bool, v_start: float, i0: int, bad_backward: int, bwd: FloatArray,
                  vc: FloatArray, soc_start: float, elec: bool, tol: float, max_iter: int,
                  v_tol: float, v_iter: int, ilim: FloatArray, v_out: FloatArray,
                  fx_out: FloatArray, full_out: FloatArray, w: FloatArray) -> int:
    """``forward_profile`` without reference counting (``jit_loop``); w: the work array."""
    n = kappa.shape[0]
    bad = bad_backward
    v0 = bwd[i0] if closed else min(v_start, bwd[0])
    nb, _ = forward_pass(p, model, kappa, grade, ds, closed, i0, v0, bwd, vc, soc_start, elec,
                         tol, max_iter, v_tol, v_iter, bool(False),  # noqa: UP018 (see above)
                         ilim, v_out, fx_out, full_out, w)
    bad += nb
    if not closed:
        full_out[n - 1] = 0.0
    return bad


@jit
def energy_pass(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                closed: bool, v: FloatArray, vc: FloatArray, fx_full: FloatArray, full: FloatArray,
                v_next: float, soc0: float, lap: float, t0: float, e_term0: float, e_cell0: float,
                ilim: FloatArray, e0_f: float, e0_r: float, ilim_next: FloatArray,
                out: FloatArray) -> tuple[float, float, float, float, float, float, float]:
    """Walk the speed profile v in order, filling one row of out per node; on a closed track the
    last segment runs to v_next (the next lap's start speed). Returns (time at the end, SOC at the
    end, terminal energy [J], cell energy [J], largest drive deficit [N], I²t budget used at the
    end front, rear [A² s]). Pulse current: ilim[i] is the phase-current limit the profile was
    solved with; the I²t state is integrated from (e0_f, e0_r) along the nodes' times and
    ilim_next[i] receives the limit that state allows over node i's time step."""
    return _energy_loop(p, model, kappa, grade, ds, closed, v, vc, fx_full, full, v_next, soc0, lap,
                        t0, e_term0, e_cell0, ilim, e0_f, e0_r, ilim_next, out,
                        np.zeros((N_WORK_ROWS, 4)))


@jit_loop
def _energy_loop(p: VehicleKernel, model: int, kappa: FloatArray, grade: FloatArray, ds: float,
                 closed: bool, v: FloatArray, vc: FloatArray, fx_full: FloatArray,
                 full: FloatArray, v_next: float, soc0: float, lap: float, t0: float,
                 e_term0: float, e_cell0: float, ilim: FloatArray, e0_f: float, e0_r: float,
                 ilim_next: FloatArray, out: FloatArray,
                 w: FloatArray) -> tuple[float, float, float, float, float, float, float]:
    """``energy_pass`` without reference counting (``jit_loop``); w: the work array."""
    n = v.shape[0]
    soc = soc0
    elec = p.has_acc and (p.ideal[0] + p.ideal[1] < p.driven[0] + p.driven[1])
    ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc) if p.has_acc else math.nan
    v_dc = ocv if elec else 1e9
    t = t0
    e_term = e_term0
    e_cell = e_cell0
    worst_deficit = 0.0
    m = p.mass_kg
    e_f, e_r = e0_f, e0_r
    budgeted = p.i2t_budget[0] < math.inf or p.i2t_budget[1] < math.inf
    for i in range(n):
        last = i == n - 1
        if last:
            vn = v_next if closed else v[i]
        else:
            vn = v[i + 1]
        vi = v[i]
        a = (vn * vn - vi * vi) / (2.0 * ds) if not (last and not closed) else 0.0
        ay = vi * vi * kappa[i]
        grip_capacity(p, model, vi, a, ay, w)
        fz_total = 0.0
        for q in range(4):
            fz_total += w[FZ, q]
        drag = drag_n(p.rho, p.c_d, p.area_m2, vi)
        f_req = road_load_n(m, a, drag, p.c_rr, fz_total, grade[i])
        # the drive shares f_req in proportion to each tire's capacity at the DC voltage; the
        # voltage follows from the current that draws (V = OCV - I R): two refinements suffice
        # because the current is set by f_req, the voltage only moves the shares
        p_dc = 0.0
        cur = 0.0
        brake = 0.0
        deficit = 0.0
        full_node = full[i] != 0.0 and f_req > 0.0 and not (last and not closed)
        if full_node:
            # full throttle: the forces the forward pass found within grip, motor and power
            # limits (rescaled by the few-ppm difference of f_req); only the current follows
            tot = 0.0
            for q in range(4):
                tot += fx_full[i, q]
            motor_caps(p, vi, kappa[i], v_dc, w)
            for q in range(4):
                w[FX, q] = fx_full[i, q] * (f_req / tot if tot > 0.0 else 0.0)
            deficit = max(f_req - tot, 0.0) if tot < f_req * (1.0 - 1e-6) else 0.0
            if elec:
                p_dc = motor_states(p, vi, kappa[i], w)
                cur = pack_current_a(ocv, p.r_pack, p_dc)
        for _ in range(0 if full_node else (3 if elec else 1)):
            motor_caps(p, vi, kappa[i], v_dc, w)
            limit_drive_current(p, vi, kappa[i], v_dc, ilim[i, 0], ilim[i, 1], w)  # pulse current
            brake = 0.0
            cap_total = 0.0
            for q in range(4):
                cap = min(w[GRIP, q], w[MOTOR, q]) if p.driven[q // 2] != 0.0 else 0.0
                w[FX, q] = cap
                cap_total += cap
            if f_req > 0.0:
                if cap_total > 0.0 and p.split_opt and elec and f_req < cap_total:
                    # the optimal split shares any force front/rear with the least DC power
                    kf, kr = optimal_axle_scales_at_force(p, vi, kappa[i], f_req, w[FX, 0],
                                                          w[FX, 1], w[FX, 2], w[FX, 3])
                    for q in range(4):
                        w[FX, q] *= kf if q < 2 else kr
                elif cap_total > 0.0:
                    share = min(f_req / cap_total, 1.0)
                    for q in range(4):
                        w[FX, q] *= share
                deficit = max(f_req - cap_total, 0.0)
            else:
                deficit = 0.0
                regen = 0.0
                if p.regen and cap_total > 0.0 and vi >= p.regen_min_v:
                    share = min(-f_req / cap_total, 1.0)
                    for q in range(4):
                        w[FX, q] *= -share
                    if elec:  # within the pack's charge-current limit
                        k_chg = regen_charge_scale(p, vi, kappa[i], ocv, w)
                        for q in range(4):
                            w[FX, q] *= k_chg
                    for q in range(4):
                        regen -= w[FX, q]
                else:
                    for q in range(4):
                        w[FX, q] = 0.0
                brake = f_req + regen  # friction brakes take the rest (negative)
            if not elec:
                break
            p_dc = motor_states(p, vi, kappa[i], w)
            cur = pack_current_a(ocv, p.r_pack, p_dc)
            v_new = ocv - cur * p.r_pack
            if abs(v_new - v_dc) < 0.05:
                break
            v_dc = v_new
        if budgeted and not elec:
            motor_states(p, vi, kappa[i], w)  # the phase currents that load the I²t budget
        elif not elec:
            for q in range(4):
                for r in (W_MOTOR, T_MOTOR, I_PHASE, P_LOSS, P_DC):
                    w[r, q] = 0.0
        worst_deficit = max(worst_deficit, deficit)
        p_mech = 0.0
        for q in range(4):
            p_mech += w[FX, q] * vi
        dt = 2.0 * ds / (vi + vn) if vi + vn > 0.0 else 0.0
        row = out[i]
        row[0] = i * ds
        row[1] = t
        row[2] = lap
        row[3] = kappa[i]
        row[4] = grade[i]
        row[5] = vi
        row[6] = vc[i]
        row[7] = a
        row[8] = ay
        row[9] = drag
        row[10] = downforce_n(p.rho, p.c_df, p.area_m2, vi)
        row[11] = f_req
        row[12] = brake
        row[13] = p_mech
        row[14] = p_dc
        row[15] = ocv * cur if elec else 0.0
        row[16] = cur * cur * p.r_pack if elec else 0.0
        p_loss = 0.0
        for q in range(4):
            p_loss += w[P_LOSS, q]
        row[17] = p_loss
        row[18] = ocv - cur * p.r_pack if elec else math.nan
        row[19] = cur
        row[20] = soc
        row[21] = ocv if elec else math.nan
        row[22] = e_term / 3600.0
        row[23] = e_cell / 3600.0
        row[24] = deficit
        row[25] = ilim[i, 0]
        row[26] = ilim[i, 1]
        row[27] = e_f
        row[28] = e_r
        col = N_SCALAR
        for b in range(_BLOCK_ROWS.shape[0]):
            for q in range(4):
                row[col] = w[_BLOCK_ROWS[b], q]
                col += 1
        # advance to the next node
        if budgeted:  # pulse current: the limit this state allows over this node's step
            ilim_next[i, 0] = allowed_current_a(p.i_max[0], p.i_cont[0], p.i2t_budget[0], e_f, dt)
            ilim_next[i, 1] = allowed_current_a(p.i_max[1], p.i_cont[1], p.i2t_budget[1], e_r, dt)
            e_f = budget_step(e_f, axle_current_a(p, 0, w), p.i_cont[0], p.i2t_budget[0], dt)
            e_r = budget_step(e_r, axle_current_a(p, 1, w), p.i_cont[1], p.i2t_budget[1], dt)
        else:
            ilim_next[i, 0] = ilim[i, 0]
            ilim_next[i, 1] = ilim[i, 1]
        t += dt
        e_term += p_dc * dt
        if elec:
            e_cell += ocv * cur * dt
            soc -= cur * dt / p.capacity_c
            v_dc = ocv - cur * p.r_pack
            ocv = ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc)
    return t, soc, e_term, e_cell, worst_deficit, e_f, e_r


@dataclass
class LapSettings:
    """Numerical settings of the lap solver."""

    model: str = "two_track"
    tol_mps2: float = 1e-6
    max_iter: int = 50
    v_tol_v: float = 0.02
    v_iter: int = 20
    table_points: int = 160
    # endurance: a flying lap's speed profile is reused while the lap-start OCV stays within this
    # of the one it was computed at (the energy pass always integrates SOC exactly); 0: every lap
    profile_ocv_tol_v: float = 2.0
    # pulse current (models/current_budget.py): the per-node current limit depends on the time
    # history, so a lap is solved, its I²t state integrated, the limits re-derived and the lap
    # re-solved until no node's limit moves by more than current_tol_a [A] (at most
    # current_iterations solves); a flying profile is reused while the lap-start I²t state stays
    # within i2t_profile_tol of the budget (fraction) of the one it was solved at
    current_tol_a: float = 0.5
    current_iterations: int = 30
    i2t_profile_tol: float = 1e-3


@dataclass
class LapResult:
    """A lap (or a run of laps); ``columns`` per node, per tire ``_fl`` ... ."""

    columns: dict[str, np.ndarray]
    track: str
    closed: bool
    lap_times_s: list[float]
    lap_energy_terminal_wh: list[float]
    lap_energy_cells_wh: list[float]
    nonconverged: int
    max_drive_deficit_n: float
    has_electrical: bool
    soc_end: float
    profiles_computed: int = 1
    warnings: list[str] = field(default_factory=list)
    # distance [m] from the start at which SOC first fell below the pack's min_soc (None: never)
    min_soc_distance_m: float | None = None
    # pulse current: fixed-point solves per lap (1: the budget never bound or is unlimited; 0: a
    # lap that reused an earlier lap's profile) and the I²t budget used at the end [A² s]
    current_iterations: list[int] = field(default_factory=list)
    i2t_used_end_a2s: tuple[float, float] = (0.0, 0.0)
    current_warnings: list[str] = field(default_factory=list)  # limits that did not settle

    def __getitem__(self, key: str) -> np.ndarray:
        return self.columns[key]

    @property
    def time_s(self) -> float:
        return float(sum(self.lap_times_s))


def column_names() -> list[str]:
    names = list(SCALAR_COLUMNS)
    for block, _ in TIRE_BLOCKS:
        names += [f"{block}_{t}" for t in TIRES]
    return names


# --- corner-speed table cache: the table depends on the packed vehicle, the model, the DC voltage
# it is solved at and its size only (its curvature grid is fixed: KAPPA_MIN_1PM .. 0.5 1/m), not
# on the track; so laps, studies and tunings that drive the same car at the same voltage share
# one. Keyed by every field of the VehicleKernel (arrays by dtype, shape and bytes): a car that
# differs in any parameter is a different key.
_CORNER_CACHE: OrderedDict[tuple[object, ...], tuple[FloatArray, FloatArray]] = OrderedDict()
CORNER_CACHE_SIZE = 64  # tables kept (least recently used dropped); each 2 x table_points floats
_corner_stats = {"hits": 0, "misses": 0}


def corner_table_key(p: VehicleKernel, model: int, v_dc: float, points: int) -> tuple[object, ...]:
    """The corner table's cache key: every input it depends on (hashable)."""
    fields = tuple((f.dtype.str, f.shape, f.tobytes()) if isinstance(f, np.ndarray) else f
                   for f in p)
    return fields, int(model), float(v_dc), int(points)


def corner_table_cache_info() -> dict[str, int]:
    """Hits, misses and tables held by the corner-table cache (since the last clear)."""
    return {**_corner_stats, "size": len(_CORNER_CACHE)}


def clear_corner_table_cache() -> None:
    """Forget every cached corner table and backward pass (and the hit/miss counts)."""
    _CORNER_CACHE.clear()
    _corner_stats.update(hits=0, misses=0)
    _BACKWARD_CACHE.clear()  # built on the corner tables
    _backward_stats.update(hits=0, misses=0)


def _corner_table(p: VehicleKernel, model: int, ocv: float, points: int) -> tuple[FloatArray, FloatArray]:
    """(log kappa, log v_corner) of the cornering limit, from the cache when this car, model,
    voltage and size were tabulated before (copies: callers may write into them)."""
    v_dc = ocv if math.isfinite(ocv) else 1e9
    key = corner_table_key(p, model, v_dc, points)
    hit = _CORNER_CACHE.get(key)
    if hit is not None:
        _CORNER_CACHE.move_to_end(key)
        _corner_stats["hits"] += 1
        return hit[0].copy(), hit[1].copy()
    _corner_stats["misses"] += 1
    kappas = np.geomspace(KAPPA_MIN_1PM, 0.5, points)
    vtab = np.empty(points)
    corner_speed_table(p, model, kappas, v_dc, vtab)
    if not np.all(np.isfinite(vtab[-1:])) or vtab[-1] <= 0:
        raise LapError("the car cannot hold even a 2 m radius turn at walking pace: check mu_lat "
                       "and mass")
    vtab = np.minimum(vtab, V_CEILING_MPS)
    vtab = np.maximum(vtab, 1e-3)
    table = (np.log(kappas), np.log(vtab))
    _CORNER_CACHE[key] = table
    while len(_CORNER_CACHE) > CORNER_CACHE_SIZE:
        _CORNER_CACHE.popitem(last=False)
    return table[0].copy(), table[1].copy()


# --- backward-pass cache: a lap's cornering limits and backward pass depend on the car (through
# the corner table and the braking solves), the track's curvature, grade, spacing and closure and
# the solver tolerances, never on the state of charge or the current limits: an endurance's speed
# profiles and repeated laps of one car on one track share one.
_BACKWARD_CACHE: OrderedDict[tuple[object, ...], tuple[FloatArray, FloatArray, int, int]] = OrderedDict()
BACKWARD_CACHE_SIZE = 16  # entries kept (least recently used dropped); each 2 x nodes floats
_backward_stats = {"hits": 0, "misses": 0}


def backward_pass_cache_info() -> dict[str, int]:
    """Hits, misses and entries of the backward-pass cache (since the last clear)."""
    return {**_backward_stats, "size": len(_BACKWARD_CACHE)}


def _backward(p: VehicleKernel, model: int, table_key: tuple[object, ...], kappa: FloatArray,
              grade: FloatArray, ds: float, closed: bool, logk: FloatArray, logv: FloatArray,
              tol: float, max_iter: int) -> tuple[FloatArray, FloatArray, int, int]:
    """(cornering limits, backward-pass speeds, non-converged solves, start node), cached."""
    key = (table_key, kappa.tobytes(), grade.tobytes(), float(ds), bool(closed), float(tol),
           int(max_iter))
    hit = _BACKWARD_CACHE.get(key)
    if hit is not None:
        _BACKWARD_CACHE.move_to_end(key)
        _backward_stats["hits"] += 1
        return hit
    _backward_stats["misses"] += 1
    vc, bwd = np.empty(kappa.size), np.empty(kappa.size)
    bad, i0 = backward_profile(p, model, kappa, grade, ds, closed, logk, logv, tol, max_iter, vc,
                               bwd)
    entry = (vc, bwd, int(bad), int(i0))
    _BACKWARD_CACHE[key] = entry
    while len(_BACKWARD_CACHE) > BACKWARD_CACHE_SIZE:
        _BACKWARD_CACHE.popitem(last=False)
    return entry


def _check_pack(vehicle: Vehicle, p: VehicleKernel) -> None:
    acc = vehicle.accumulator
    if acc is None or not vehicle.has_motors:
        return
    limit = vehicle.power_limit.effective_limit_w
    ocv_max = acc.cells_series * max(acc.ocv_v)
    p_max = ocv_max ** 2 / (4 * acc.resistance_ohm)
    if vehicle.power_limit.mode.value == "electrical" and p_max < limit:
        raise LapError(
            f"vehicle.accumulator cannot supply the power limit at any SOC: at most "
            f"{p_max / 1e3:.1f} kW (OCV {ocv_max:.0f} V, R {acc.resistance_ohm * 1e3:.1f} mOhm) "
            f"< {limit / 1e3:.1f} kW")


def run_laps(vehicle: Vehicle, track: Track, n_laps: int = 1, v_start_mps: float = 0.0,
             settings: LapSettings | None = None, standing_start: bool = True,
             i2t_used_a2s: tuple[float, float] = (0.0, 0.0)) -> LapResult:
    """Drive ``n_laps`` of ``track`` (closed) or the open track once.

    Closed track, standing_start: lap 1 from rest at the line, the rest flying; a flying lap's
    speed profile is recomputed when the lap-start OCV moved by more than
    ``settings.profile_ocv_tol_v``. standing_start=False: every lap flying.

    Pulse current (motors with ``peak_current_duration_s``): ``i2t_used_a2s`` is the controllers'
    I²t state at the start, (front, rear) [A² s] (0: cold); it is carried from lap to lap, and each
    lap is solved to a fixed point of its per-node current limits (``LapSettings``).
    """
    s = settings or LapSettings()
    if s.model not in MODEL_CODES:
        raise ValueError(f"model = {s.model!r}: expected one of {sorted(MODEL_CODES)}")
    if n_laps < 1:
        raise ValueError(f"n_laps = {n_laps}: expected >= 1")
    if not track.closed and n_laps != 1:
        raise ValueError(f"track {track.name!r} is open: n_laps must be 1")
    p = pack(vehicle.validate())
    _check_pack(vehicle, p)
    model = MODEL_CODES[s.model]
    kappa = np.ascontiguousarray(track.curvature_1pm, dtype=np.float64)
    grade = np.ascontiguousarray(track.grade_rad, dtype=np.float64)
    n = kappa.size
    ds = float(track.ds_m)
    elec = bool(p.has_acc and vehicle.has_motors)
    soc = p.soc0
    out = np.empty((n * n_laps, N_COLS))
    t = 0.0
    e_term = 0.0
    e_cell = 0.0
    lap_times, lap_e_term, lap_e_cell = [], [], []
    bad = 0
    worst = 0.0
    profiles = 0
    warnings: list[str] = []
    ocv_table = float(ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc)) if p.has_acc else math.nan
    logk, logv = _corner_table(p, model, ocv_table, s.table_points)
    table_key = corner_table_key(p, model, ocv_table if math.isfinite(ocv_table) else 1e9,
                                 s.table_points)
    # pulse current: I²t state carried across laps; per-node limits start at the peak
    budget = np.array(p.i2t_budget)
    budgeted = bool(np.any(np.isfinite(budget)))
    i_peak = np.tile(np.array(p.i_max, dtype=np.float64), (n, 1))
    e_i2t = (float(i2t_used_a2s[0]), float(i2t_used_a2s[1]))
    iterations: list[int] = []
    current_warnings: list[str] = []  # not in ``warnings``: those say the pack ran out

    def profile(closed_pass: bool, v0: float, soc0: float, ilim: FloatArray) -> _Profile:
        # speed_profile's two passes: the backward one shared by every profile of this car on
        # this track (cached), the forward one from this lap's state of charge and limits
        vc, bwd, bad_b, i0 = _backward(p, model, table_key, kappa, grade, ds, closed_pass, logk,
                                       logv, s.tol_mps2, s.max_iter)
        v_out, full = np.empty(n), np.zeros(n)
        fx = np.zeros((n, 4))
        nb = forward_profile(p, model, kappa, grade, ds, closed_pass, v0, i0, bad_b, bwd, vc, soc0,
                             elec, s.tol_mps2, s.max_iter, s.v_tol_v, s.v_iter, ilim, v_out, fx,
                             full)
        return v_out, vc.copy(), nb, fx, full

    def same_i2t(a: tuple[float, float], b: tuple[float, float]) -> bool:
        return all(not math.isfinite(B) or abs(x - y) <= s.i2t_profile_tol * B
                   for x, y, B in zip(a, b, budget, strict=True))

    # flying-lap profile, the lap-start OCV, I²t state and limits it was solved at
    fly: tuple[FloatArray, FloatArray, int, FloatArray, FloatArray, float, tuple[float, float],
               FloatArray] | None = None
    for lap in range(n_laps):
        ocv = float(ocv_v(p.ocv_soc, p.ocv_cell, p.n_series, soc)) if elec else 0.0
        standing = track.closed and lap == 0 and standing_start
        reuse = (fly is not None and abs(ocv - fly[5]) <= s.profile_ocv_tol_v and not standing
                 and same_i2t(e_i2t, fly[6]))
        rows = out[lap * n:(lap + 1) * n]
        # the fixed point starts from the last lap's limits (warm: fewer solves when only the OCV
        # moved), from the peak on the first lap and the standing start
        ilim = fly[7] if (fly is not None and budgeted and not standing) else i_peak
        ilim_next = np.empty((n, 2))
        solves = 0
        while True:  # fixed point of the per-node current limits (one pass without a budget)
            if not reuse:
                fly = profile(track.closed, float(v_start_mps), soc, ilim) + (ocv, e_i2t, ilim)
                bad += fly[2]
                profiles += 1
                solves += 1
            assert fly is not None  # reuse: a flying profile from an earlier lap
            v_f, vc_f, _, fx_f, full_f = fly[:5]
            use_v, use_fx, use_full = v_f, fx_f, full_f
            if standing:
                use_v, use_fx, use_full = np.empty(n), np.zeros((n, 4)), np.zeros(n)
                nb, _ = standing_profile(p, model, kappa, grade, ds, v_f, vc_f, fx_f, full_f, soc,
                                         elec, s.tol_mps2, s.max_iter, s.v_tol_v, s.v_iter, ilim,
                                         use_v, use_fx, use_full)
                bad += nb
                profiles += 1
            v_next = float(v_f[0]) if track.closed else float(use_v[-1])
            t_end, soc_end, e_term_new, e_cell_new, deficit, ef, er = energy_pass(
                p, model, kappa, grade, ds, track.closed, use_v, vc_f, use_fx, use_full, v_next,
                soc, float(lap + 1), t, e_term, e_cell, ilim, e_i2t[0], e_i2t[1], ilim_next, rows)
            if reuse or not budgeted or float(np.max(np.abs(ilim_next - ilim))) <= s.current_tol_a:
                break
            if solves >= s.current_iterations:
                current_warnings.append(
                    f"lap {lap + 1}: the pulse-current limits did not settle in {solves} solves "
                    f"(largest change {float(np.max(np.abs(ilim_next - ilim))):.2f} A > "
                    f"{s.current_tol_a} A); the last solve is kept")
                break
            ilim, ilim_next = ilim_next, np.empty((n, 2))
        if budgeted and not reuse:
            fly = fly[:7] + (ilim,)
        iterations.append(0 if reuse else solves)
        soc = soc_end
        e_i2t = (float(ef), float(er))
        lap_times.append(t_end - t)
        lap_e_term.append((e_term_new - e_term) / 3600.0)
        lap_e_cell.append((e_cell_new - e_cell) / 3600.0)
        t, e_term, e_cell = t_end, e_term_new, e_cell_new
        worst = max(worst, deficit)
    cols = {name: out[:, c] for c, name in enumerate(column_names())}  # views of one buffer
    cols["distance_m"] = cols["distance_m"] + np.repeat(np.arange(n_laps) * track.length_m, n)
    empty_at = None
    acc = vehicle.accumulator
    if elec and acc is not None:  # elec: the car has an accumulator
        below = np.flatnonzero(cols["soc"] < acc.min_soc)
        if below.size:
            j = int(below[0])
            empty_at = float(cols["distance_m"][j])
            warnings.append(
                f"pack runs out: SOC falls below min_soc {acc.min_soc} at "
                f"{empty_at:.0f} m (lap {int(cols['lap'][j])} of {n_laps}); SOC at the end "
                f"{soc:.3f}. Past that point the pack is assumed to keep delivering at the OCV of "
                "its lowest table point, which no BMS would allow")
    return LapResult(columns=cols, track=track.name, closed=track.closed, lap_times_s=lap_times,
                     lap_energy_terminal_wh=lap_e_term, lap_energy_cells_wh=lap_e_cell,
                     nonconverged=int(bad), max_drive_deficit_n=float(worst),
                     has_electrical=elec, soc_end=float(soc), profiles_computed=profiles,
                     warnings=warnings, min_soc_distance_m=empty_at,
                     current_iterations=iterations, i2t_used_end_a2s=e_i2t,
                     current_warnings=current_warnings)
