"""The guide's five acceleration-event plots ("Accel @ 80 kW Plots")."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from models.forward.motor import torque_envelope_nm
from models.params import G_MPS2, Vehicle
from models.solvers.accel import TIRES, AccelResult
from reports.png_figure import PngFigure

_STYLE = {"fl": ("C0", "-"), "fr": ("C1", "--"), "rl": ("C2", "-"), "rr": ("C3", "--")}


def write_accel_plots(res: AccelResult, vehicle: Vehicle, out_dir: Path) -> list[Path]:
    """Write accel.png, mech_power.png, tire_power.png, tire_torque.png, torque_speed.png."""
    c = res.columns
    t = c["time_s"]
    v = c["speed_mps"]
    r = vehicle.tire_radius_m
    paths = []
    fig = PngFigure()  # one figure, one draw per file

    ax = fig.axes((7, 4))
    ax.plot(t, c["accel_mps2"] / G_MPS2)
    on = np.flatnonzero(c["power_limited"] > 0.5)
    if on.size:
        ax.axvline(t[on[0]], color="grey", ls=":", label=f"power limit from {t[on[0]]:.2f} s")
        ax.legend()
    ax.set(xlabel="time [s]", ylabel="longitudinal acceleration [g]",
           title=f"{vehicle.name}: acceleration, 0-{res.distance_m:g} m in {res.finish_time_s:.3f} s")
    ax.grid(alpha=0.3)
    paths.append(out_dir / "accel.png")
    fig.save(paths[-1])

    ax = fig.axes((7, 4))
    ax.plot(t, c["p_mech_w"] / 1e3, label="mechanical (sum F_x v)")
    if res.has_electrical:
        ax.plot(t, c["p_terminal_w"] / 1e3, label="electrical at terminals")
        ax.plot(t, c["p_cells_w"] / 1e3, label="at the cells")
    ax.set(xlabel="time [s]", ylabel="power [kW]", title="total power")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(out_dir / "mech_power.png")
    fig.save(paths[-1])

    for name, key, scale, unit in (("tire_power", "power", 1e-3, "kW"),
                                   ("tire_torque", "torque", 1.0, "Nm")):
        ax = fig.axes((7, 4))
        for k in TIRES:
            y = c[f"fx_n_{k}"] * (v if key == "power" else r) * scale
            col, ls = _STYLE[k]
            ax.plot(t, y, color=col, ls=ls, label=f"{k} (peak {y.max():.0f} {unit})")
        ax.set(xlabel="time [s]", ylabel=f"tire {key} [{unit}]", title=f"individual tire {key}s")
        ax.legend()
        ax.grid(alpha=0.3)
        paths.append(out_dir / f"{name}.png")
        fig.save(paths[-1])

    ax = fig.axes((7, 4))
    wheel_rpm = v / r * 30.0 / np.pi
    for k in TIRES:
        col, ls = _STYLE[k]
        ax.plot(wheel_rpm, c[f"fx_n_{k}"] * r, color=col, ls=ls, label=f"{k} used")
    for axle in ("front", "rear"):
        a = getattr(vehicle, axle)
        if not (a.driven and a.motor is not None):
            continue
        m = a.motor
        v_dc = float(np.nanmax(c["ocv_v"])) if res.has_electrical else 1e9
        w_wheel = np.linspace(0, wheel_rpm.max() * 1.2 * np.pi / 30.0, 200)
        env = (torque_envelope_nm(m, w_wheel * a.gear_ratio, v_dc)
               * a.gear_ratio * a.transmission_efficiency * (2 / a.motors))
        ax.plot(w_wheel * 30 / np.pi, env, color="k", ls=":" if axle == "front" else "-.",
                label=f"{axle} motor envelope at wheel (OCV)")
    ax.set(xlabel="wheel speed [rpm]", ylabel="tire torque [Nm]", title="torque-speed curves")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(out_dir / "torque_speed.png")
    fig.save(paths[-1])
    return paths
