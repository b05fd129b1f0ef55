"""Plots of a lap-solver run: speed vs distance, GG diagram, power and energy traces."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from models.params import G_MPS2, Vehicle
from reports.png_figure import PngFigure


def write_lap_plots(res, vehicle: Vehicle, out_dir: Path) -> list[Path]:
    """Write speed.png, gg.png, power.png (and energy.png with an electrical model)."""
    c = res.columns
    s = c["distance_m"]
    paths = []
    fig = PngFigure()  # one figure, one draw per file
    ax = fig.axes((9, 4))
    ax.plot(s, c["speed_mps"] * 3.6, lw=1, label="speed")
    vc = np.where(np.isfinite(c["v_corner_mps"]), c["v_corner_mps"], np.nan) * 3.6
    ax.plot(s, vc, lw=0.6, ls=":", color="grey", label="cornering limit")
    ax.set(xlabel="distance [m]", ylabel="speed [km/h]",
           title=f"{vehicle.name} on {res.track}: {res.time_s:.2f} s",
           ylim=(0, np.nanmax(c["speed_mps"]) * 3.6 * 1.15))
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(out_dir / "speed.png")
    fig.save(paths[-1])

    ax = fig.axes((5, 5))
    ax.scatter(c["accel_lat_mps2"] / G_MPS2, c["accel_long_mps2"] / G_MPS2, s=2,
               c=c["speed_mps"], cmap="viridis")
    ax.set(xlabel="lateral acceleration [g]", ylabel="longitudinal acceleration [g]",
           title="GG diagram", aspect="equal")
    ax.grid(alpha=0.3)
    paths.append(out_dir / "gg.png")
    fig.save(paths[-1])

    ax = fig.axes((9, 4))
    ax.plot(s, c["p_mech_w"] / 1e3, lw=0.8, label="mechanical")
    if res.has_electrical:
        ax.plot(s, c["p_terminal_w"] / 1e3, lw=0.8, label="terminals")
        ax.plot(s, c["p_cells_w"] / 1e3, lw=0.8, label="cells")
    ax.set(xlabel="distance [m]", ylabel="power [kW]", title="power")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(out_dir / "power.png")
    fig.save(paths[-1])

    if res.has_electrical:
        ax1 = fig.axes((9, 4), twin=True)
        ax1.plot(s, c["energy_terminal_wh"] / 1e3, label="energy at terminals")
        ax1.plot(s, c["energy_cells_wh"] / 1e3, label="energy at cells")
        ax1.set(xlabel="distance [m]", ylabel="energy [kWh]")
        ax2 = ax1.twinx()
        ax2.plot(s, c["soc"], color="k", lw=0.8, ls="--", label="SOC")
        ax2.set_ylabel("SOC [-]")
        ax1.legend(loc="upper left")
        ax1.grid(alpha=0.3)
        ax1.set_title("energy and state of charge")
        paths.append(out_dir / "energy.png")
        fig.save(paths[-1])
    return paths
