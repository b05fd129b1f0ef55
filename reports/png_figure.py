"""One matplotlib figure reused for a series of PNGs, drawn once per file.

``pyplot`` + ``tight_layout`` + ``savefig`` drew each figure three times (the layout pass, a
layout-engine pre-draw in ``savefig`` and the real draw) and made a new figure per file; here the
Agg canvas of a single :class:`~matplotlib.figure.Figure` is reused, the axes sit at fixed
margins in inches (room for the tick labels, axis labels and title at the default font sizes),
and each file costs one draw. ``pyplot`` is never imported (no global figure registry, no GUI
backend selection). Two more per-file savings: the title sits at the top of the axes
(``axes.titley = 1``: matplotlib's automatic title placement measured every tick label once more
per file, only to lift the title over top-side tick labels or a y offset text, which these plots
do not have), and the PNG is deflated at zlib level 1 (the same pixels, files ~6 % larger)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: margins around the axes [in]: left, bottom, right, top (right: a twin y-axis needs ``twin=True``)
MARGINS_IN = (0.85, 0.55, 0.2, 0.35)
TWIN_RIGHT_IN = 0.75
DPI = 110


class PngFigure:
    """A reusable figure: ``axes(size)`` clears it and returns a fresh axes, ``save(path)``
    writes the PNG (one draw)."""

    def __init__(self) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure()
        FigureCanvasAgg(self.figure)

    def axes(self, size_in: tuple[float, float], twin: bool = False) -> Any:
        """Clear the figure, size it ``size_in`` (width, height) [in] and add one axes at the
        fixed margins (a wider right margin with ``twin=True`` for a ``twinx`` axis)."""
        fig = self.figure
        fig.clear()
        fig.set_size_inches(*size_in)
        w, h = size_in
        left, bottom, right, top = MARGINS_IN
        if twin:
            right = TWIN_RIGHT_IN
        import matplotlib

        with matplotlib.rc_context({"axes.titley": 1.0}):
            return fig.add_axes((left / w, bottom / h, 1.0 - (left + right) / w, 1.0 - (bottom + top) / h))

    def save(self, path: Path) -> Path:
        """Write the figure to ``path`` as PNG at :data:`DPI`."""
        self.figure.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
        return path
