"""Controller current limit: peak, continuous, pulse curve, not-observed paths."""

import numpy as np
import pytest

from calibration.current_limit import fit_current_limit
from calibration.results import FitStatus
from calibration.runs import corner_view
from tests.calibration import synthetic as syn

TOL_A = 5.0
K_SE = 3.0


def check(r, truth):
    assert r.status is FitStatus.OK, r.reason
    assert abs(r.value - truth) <= TOL_A, (r.value, truth)
    assert abs(r.value - truth) <= max(K_SE * r.std_error, 0.5), (r.value, truth, r.std_error)


def test_guide_limit_from_dyno(car, dyno):
    fit = fit_current_limit([dyno["rear"]["shaft"]], kt_design_nm_per_a=0.217)
    check(fit.peak, 200.0)
    assert fit.peak.name == "motor.phase_current_limit_a"
    # 1.5 s steps: no limited episode lasts 10 s, so continuous is not observed (with a bound)
    assert fit.continuous.status is FitStatus.NOT_OBSERVED
    assert "lower bound" in fit.continuous.reason
    assert fit.continuous.name == "motor.continuous_current_a"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_peak_and_continuous(seed):
    rng = np.random.default_rng(seed)
    peak = rng.uniform(150, 270)
    cont = peak - rng.uniform(20, 60)
    m = syn.MotorTruth(kt_design_nm_per_a=0.2, peak_limit_a=peak, continuous_limit_a=cont,
                       peak_time_s=rng.uniform(1.0, 3.0))
    steps = syn.dyno_run(m, seed=seed, currents_a=(40, 100, peak * 0.9, peak + 30, peak + 60))
    hold = syn.dyno_run(m, seed=seed + 50, currents_a=(peak + 40,), speeds_rpm=(2500,),
                        hold_s=25.0)
    fit = fit_current_limit([steps, hold], kt_design_nm_per_a=0.2, continuous_s=10.0)
    check(fit.peak, peak)
    check(fit.continuous, cont)
    p = fit.pulse
    measured = np.isfinite(p.current_a)
    assert measured[:4].all()
    # pulse performance never rises with pulse time, and the bound never below the measurement
    c = p.current_a[measured]
    assert np.all(np.diff(c) <= 1e-9)
    assert np.all(p.lower_bound_a[measured] >= c - 1e-9)
    assert p.current_a[0] == pytest.approx(peak, abs=TOL_A)
    i10 = list(p.pulse_time_s).index(10.0)
    assert p.current_a[i10] == pytest.approx(cont, abs=TOL_A)
    ax = fit.plot()
    assert ax.get_xscale() == "log"


def test_from_track_corner(car, track):
    fit = fit_current_limit([corner_view(track, c) for c in ("rl", "rr")],
                            kt_design_nm_per_a=car.rear.kt_design_nm_per_a)
    check(fit.peak, 200.0)
    front = fit_current_limit([corner_view(track, "fl")],
                              kt_design_nm_per_a=car.front.kt_design_nm_per_a)
    check(front.peak, 200.0)


def test_never_asked_beyond_limit(car):
    df = syn.dyno_run(car.rear, seed=3, currents_a=(30, 80, 150))
    fit = fit_current_limit(df, kt_design_nm_per_a=0.217)
    assert fit.peak.status is FitStatus.NOT_OBSERVED
    assert "never seen limiting" in fit.peak.reason and np.isnan(fit.peak.value)
    assert fit.peak.diagnostics["max_current_a"] == pytest.approx(150, abs=5)


def test_single_plateau_without_command_not_identifiable(car):
    df = syn.dyno_run(car.rear, seed=4, currents_a=(50, 120, 300), speeds_rpm=(2000,))
    fit = fit_current_limit(df.drop(columns="torque_cmd_nm"))
    assert fit.peak.status is FitStatus.NOT_IDENTIFIABLE
    assert "operating point" in fit.peak.reason
    # two separate plateaus at the top: accepted as plateau evidence
    df2 = syn.dyno_run(car.rear, seed=4, currents_a=(50, 300), speeds_rpm=(2000, 3000))
    fit2 = fit_current_limit(df2.drop(columns="torque_cmd_nm"))
    check(fit2.peak, 200.0)
    assert fit2.peak.diagnostics["rules"]["evidence"] == ["plateau"]


def test_max_speed_drops_voltage_limited_evidence(car):
    df = syn.dyno_run(car.rear, seed=8, currents_a=(50, 300), speeds_rpm=(2000, 6000))
    fit = fit_current_limit(df, kt_design_nm_per_a=0.217, max_speed_rpm=4000)
    check(fit.peak, 200.0)
    assert (fit.episodes["start_s"] < df["time_s"].iloc[-1] / 2).all()  # only the 2000 rpm half
