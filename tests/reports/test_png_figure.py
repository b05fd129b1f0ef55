"""The event plots (one reused figure, fixed margins, one draw per file): the same files as
before, and no label, tick label, title or legend cut off by the fixed margins."""

import numpy as np
import pytest
from PIL import Image

from models.solvers.accel import run_accel
from models.solvers.lap import run_laps
from models.track import load_track
from reports import png_figure
from reports.accel_plots import write_accel_plots
from reports.lap_plots import write_lap_plots


@pytest.fixture
def extents(monkeypatch):
    """Per saved file: (name, the figure's size [in], the bounding box of everything drawn [in])."""
    seen = []
    save = png_figure.PngFigure.save

    def checked(self, path):
        fig = self.figure
        seen.append((path.name, tuple(fig.get_size_inches()),
                     fig.get_tightbbox(fig.canvas.get_renderer())))
        return save(self, path)

    monkeypatch.setattr(png_figure.PngFigure, "save", checked)
    return seen


def _assert_inside(extents, tol_in=0.01):
    for name, (w, h), bb in extents:
        assert bb.x0 >= -tol_in and bb.y0 >= -tol_in, (name, bb)
        assert bb.x1 <= w + tol_in and bb.y1 <= h + tol_in, (name, bb, (w, h))


@pytest.mark.parametrize("vehicle", ["wr217e", "traction_limit_80kw"])
def test_accel_plots_are_whole_and_sized_as_before(tmp_path, extents, vehicle, request):
    from pipelines.config import load_vehicle

    v = load_vehicle(vehicle)
    paths = write_accel_plots(run_accel(v), v, tmp_path)
    assert [p.name for p in paths] == ["accel.png", "mech_power.png", "tire_power.png",
                                       "tire_torque.png", "torque_speed.png"]
    for p in paths:  # 7 x 4 in at 110 dpi, as with pyplot + tight_layout before
        assert Image.open(p).size == (770, 440), p.name
    assert len(extents) == 5
    _assert_inside(extents)


def test_lap_plots_are_whole_and_sized_as_before(tmp_path, extents, wr217e):
    res = run_laps(wr217e, load_track("fsae_autocross", ds_m=1.0))
    paths = write_lap_plots(res, wr217e, tmp_path)
    names = [p.name for p in paths]
    assert names == ["speed.png", "gg.png", "power.png"] + (["energy.png"] if res.has_electrical else [])
    sizes = {"speed.png": (990, 440), "gg.png": (550, 550), "power.png": (990, 440), "energy.png": (990, 440)}
    for p in paths:
        assert Image.open(p).size == sizes[p.name], p.name
        assert np.asarray(Image.open(p).convert("L")).std() > 5  # something is drawn
    _assert_inside(extents)
