"""Result object, status rules, confidence intervals and comparison."""

import math

import numpy as np
import pytest

from calibration.results import FitResult, FitStatus, compare, not_observed, t_interval


def _ok(value, se, name="a"):
    return FitResult(name=name, value=value, unit="-", status="ok", std_error=se,
                     ci=t_interval(value, se, 100))


def test_status_rules():
    with pytest.raises(ValueError):
        FitResult(name="x", value=math.nan, unit="-", status=FitStatus.OK)
    with pytest.raises(ValueError):
        FitResult(name="x", value=1.0, unit="-", status=FitStatus.NOT_IDENTIFIABLE)
    r = not_observed("x", "A", "no data", n_rows=4)
    assert r.status is FitStatus.NOT_OBSERVED and str(r.status) == "not_observed"
    assert r.mask.shape == (4,) and not r.mask.any()
    rec = r.to_record()
    assert rec["value"] is None and rec["status"] == "not_observed" and rec["reason"] == "no data"


def test_t_interval_level():
    lo, hi = t_interval(1.0, 0.1, 1e6, 0.95)
    assert hi - 1.0 == pytest.approx(1.96 * 0.1, rel=1e-3)
    assert 1.0 - lo == pytest.approx(hi - 1.0)


def test_compare():
    a, b = _ok(1.0, 0.01), _ok(1.015, 0.01, "b")
    ag = compare(a, b)
    assert ag.agree and ag.z == pytest.approx(-0.015 / math.hypot(0.01, 0.01))
    ag = compare(a, _ok(1.1, 0.01, "b"))
    assert not ag.agree and "combined std errors" in ag.reason
    ag = compare(a, not_observed("b", "-", "nothing"))
    assert ag.status is FitStatus.NOT_OBSERVED and not ag.agree


def test_plot_draws(tmp_path):
    import matplotlib.pyplot as plt
    x = np.linspace(0, 1, 20)
    r = FitResult(name="k", value=2.0, unit="-", status="ok", x=x, y=2 * x, y_model=2 * x,
                  mask=x > 0.2)
    ax = r.plot()
    assert len(ax.lines) == 3
    plt.close("all")
