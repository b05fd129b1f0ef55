"""First-order propagation of fit standard errors into simulated metrics."""

import math

import pytest

from models.studies.events import accel_metrics
from models.studies.parameters import with_params
from models.studies.uncertainty import propagate


def test_linear_metrics_are_exact(wr217e):
    """m = 2·mass + 3·c_d: σ_m = sqrt((2σ_mass)² + (3σ_cd)²), signed parts 2σ and 3σ."""
    def evaluate(v):
        return {"m": 2.0 * v.mass_kg + 3.0 * v.c_d, "mass_only": v.mass_kg, "nan": math.nan}
    u = propagate(wr217e, {"mass_kg": 4.0, "c_d": 0.1}, evaluate)
    m = u.metrics["m"]
    assert m.value == pytest.approx(2.0 * wr217e.mass_kg + 3.0 * wr217e.c_d)
    assert m.contributions == pytest.approx({"mass_kg": 8.0, "c_d": 0.3})
    assert m.std == pytest.approx(math.hypot(8.0, 0.3))
    assert u.metrics["mass_only"].std == pytest.approx(4.0)
    assert u.metrics["nan"].std is None and u.metrics["nan"].value is None
    assert u.evaluations == 5 and u.one_sided == []
    d = u.as_dict()
    assert list(d["metrics"]["m"]["contributions"]) == ["mass_kg", "c_d"]  # largest first


def test_one_sided_at_a_bound(wr217e):
    """η = 0.95 ± 0.08 would leave (0, 1]: the lower side alone gives the slope."""
    u = propagate(wr217e, {"rear.transmission_efficiency": 0.08},
                  lambda v: {"eta2": v.rear.transmission_efficiency * 2.0})
    assert u.one_sided == ["rear.transmission_efficiency"]
    assert u.metrics["eta2"].std == pytest.approx(0.16)


def test_accel_time_from_mass_matches_a_wide_difference(wr217e):
    """The accel time's σ from the mass's σ equals |∂t/∂m|·σ from a wider difference (the
    response is smooth), with the sign of the physics: heavier is slower."""
    sigma = 2.0
    u = propagate(wr217e, {"mass_kg": sigma}, lambda v: {"t": accel_metrics(v)["time_s"]})
    m, h = wr217e.mass_kg, 10.0
    slope = (accel_metrics(with_params(wr217e, {"mass_kg": m + h}))["time_s"]
             - accel_metrics(with_params(wr217e, {"mass_kg": m - h}))["time_s"]) / (2 * h)
    c = u.metrics["t"].contributions["mass_kg"]
    assert slope > 0 and c > 0
    assert c == pytest.approx(slope * sigma, rel=0.1)
    assert u.metrics["t"].std == pytest.approx(abs(c))


def test_bad_sigmas(wr217e):
    with pytest.raises(ValueError, match="finite and >= 0"):
        propagate(wr217e, {"mass_kg": -1.0}, lambda v: {})
    with pytest.raises(ValueError, match="no such parameter"):
        propagate(wr217e, {"mass_kgg": 1.0}, lambda v: {})
