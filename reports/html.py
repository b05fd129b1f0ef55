"""HTML building blocks of the generated reports: every string from a log, a YAML, the catalog or
a calibration result goes through ``e`` (html.escape); figures are embedded as base64 PNG, so a
report is one self-contained file."""

from __future__ import annotations

import base64
import html
import io
import math

import numpy as np


def e(value) -> str:
    """Escaped text of anything (None as an em dash)."""
    if value is None:
        return "—"
    return html.escape(str(value), quote=True)


def num(value, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return e(value)
    if isinstance(value, (int, np.integer)):
        return e(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            return e(v)
        return e(f"{v:.{digits}g}")
    return e(value)


def table(headers: list[str], rows: list[list], cls: str = "") -> str:
    """An HTML table; every header and cell escaped (numbers formatted by num)."""
    head = "".join(f"<th>{e(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{num(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{e(cls)}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def img_bytes(png: bytes, alt: str) -> str:
    return (f'<img alt="{e(alt)}" src="data:image/png;base64,'
            f'{base64.b64encode(png).decode("ascii")}">')


def fig(figure, alt: str) -> str:
    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    figure.savefig(buf, format="png", dpi=90)
    plt.close(figure)
    return img_bytes(buf.getvalue(), alt)


def missing(what: str, why) -> str:
    return f'<p class="missing">Not available: {e(what)} — {e(why)}</p>'
