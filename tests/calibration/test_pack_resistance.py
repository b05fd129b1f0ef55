"""Pack resistance: cvxpy monotone-OCV fit and EKF recover R; excitation and collinearity checks."""

import numpy as np
import pytest

from calibration.pack_resistance import (
    OcvCurve,
    estimate_capacity_ah,
    fit_pack_resistance,
    fit_pack_resistance_ls,
    hat_basis,
)
from calibration.results import FitStatus, compare
from tests.calibration import synthetic as syn

K_SE = 3.0


def check(r, truth, rel=0.10):
    assert r.status is FitStatus.OK, r.reason
    assert abs(r.value - truth) <= rel * truth, (r.value, truth)
    assert abs(r.value - truth) <= K_SE * r.std_error, (r.value, truth, r.std_error)


@pytest.fixture(scope="module")
def pack_fit(car, track):
    return fit_pack_resistance(track, capacity_ah=car.pack.capacity_ah)


def test_both_methods_recover_r(car, track, pack_fit):
    truth = car.pack.resistance_ohm
    check(pack_fit.ls, truth)
    check(pack_fit.kalman, truth)
    assert pack_fit.agreement.status is FitStatus.OK and pack_fit.agreement.agree
    # the generator's ±15 V voltage outliers (0.4 V noise) are the samples the EKF dropped
    i = track["pack_current_a"].to_numpy()
    v_true = car.pack.ocv_v(track["soc"].to_numpy()) - i * truth
    n_out = int(np.sum(np.abs(track["pack_voltage_v"].to_numpy() - v_true) > 7.0))
    assert n_out > 0
    assert pack_fit.kalman.diagnostics["voltage_spikes"] == n_out


def test_ocv_monotone_and_close(car, track, pack_fit):
    ocv = pack_fit.ocv
    assert np.all(np.diff(ocv.ocv_v) >= -1e-6)
    s = np.linspace(ocv.soc_knots[0], ocv.soc_knots[-1], 50)
    # piecewise-linear on 0.05 knots vs the true curve: within 1 V of ~500 V
    assert np.max(np.abs(ocv(s) - car.pack.ocv_v(s))) < 1.0


@pytest.mark.parametrize("seed", [1, 2])
def test_random_draws(seed):
    rng = np.random.default_rng(seed)
    pack = syn.PackTruth(cell_resistance_ohm=rng.uniform(0.004, 0.02),
                         cells_parallel=int(rng.integers(3, 6)), soc0=rng.uniform(0.6, 0.95))
    car = syn.CarTruth(pack=pack)
    tr = syn.track_log(car, seed=seed, duration_s=150)
    fit = fit_pack_resistance(tr, capacity_ah=pack.capacity_ah)
    check(fit.ls, pack.resistance_ohm)
    check(fit.kalman, pack.resistance_ohm)


def test_no_current_variation_not_observed(car):
    tr = syn.track_log(car, seed=3, duration_s=60, constant_current_a=60.0)
    fit = fit_pack_resistance(tr, capacity_ah=car.pack.capacity_ah)
    assert fit.ls.status is FitStatus.NOT_OBSERVED and "no current variation" in fit.ls.reason
    assert fit.kalman.status is FitStatus.NOT_OBSERVED and "OCV" in fit.kalman.reason
    assert not fit.agreement.agree


def test_current_tracking_soc_not_identifiable():
    # current grows as SOC falls, in lock-step: I·R is indistinguishable from the OCV slope
    t = np.arange(0, 600, 0.1)
    soc = 0.9 - 0.5 * t / t[-1]
    i = 50 + 200 * (0.9 - soc)
    v = 500 + 100 * soc - 0.3 * i + np.random.default_rng(0).normal(0, 0.3, t.size)
    import pandas as pd
    df = pd.DataFrame({"time_s": t, "pack_voltage_v": v, "pack_current_a": i, "soc": soc})
    r = fit_pack_resistance_ls(df)
    assert r.status is FitStatus.NOT_IDENTIFIABLE and "correlated" in r.reason


def test_capacity_estimate_and_kf_without_capacity(car, track):
    q, rel, _note = estimate_capacity_ah(track)
    assert q == pytest.approx(car.pack.capacity_ah, rel=0.05)
    assert abs(q - car.pack.capacity_ah) <= 3 * rel * q
    fit = fit_pack_resistance(track)
    assert "coulomb count" in fit.kalman.diagnostics["capacity_note"]
    check(fit.kalman, car.pack.resistance_ohm)


def test_hat_basis_interpolates():
    knots = np.array([0.2, 0.5, 0.9])
    s = np.array([0.2, 0.35, 0.5, 0.9, 0.7])
    B = hat_basis(s, knots)
    o = np.array([3.0, 3.6, 4.1])
    assert np.allclose(B @ o, OcvCurve(knots, o)(s))
    assert np.allclose(B.sum(axis=1), 1.0)


def test_plot(pack_fit):
    ax = pack_fit.plot()
    assert "pack R" in ax.get_title()


def test_kf_capacity_unknown_on_short_log(car, track):
    short = track[track["time_s"] < 15.0]
    fit = fit_pack_resistance(short)
    assert fit.ls.ok
    assert fit.kalman.status is FitStatus.NOT_OBSERVED and "capacity unknown" in fit.kalman.reason
    assert fit.agreement.status is FitStatus.NOT_OBSERVED


def test_pack_resistance_from_a_dyno_run(car):
    # the generator's DC source: V = 560 V − 0.08 Ω · P/560 V, i.e. R ≈ 0.08 Ω at I = P/V
    from calibration.pack_resistance import dyno_as_pack_run
    df = syn.dyno_run(car.rear, seed=13, speeds_rpm=(1500, 4000))
    run = dyno_as_pack_run(df, capacity_ah=60.0, soc0=0.9)
    assert run["soc"].is_monotonic_decreasing
    r = fit_pack_resistance_ls(run)
    v = df["dc_voltage_v"].to_numpy()
    r_true = float(np.median(0.08 * v / 560.0))
    check(r, r_true)


def _held_current(rng, n, rate_hz, hold_s, draw):
    """n samples of a current held for uniform(*hold_s) s at a time, each level ``draw(rng)`` [A]
    (the hold is drawn before the level, as the logs below always did)."""
    i = np.zeros(n)
    k = 0
    while k < n:
        m = int(rng.uniform(*hold_s) * rate_hz)
        i[k:k + m] = draw(rng)
        k += m
    return i


def _cell_scale_log(seed=0, r_ohm=2e-3, n=6000, rate_hz=10.0, capacity_ah=3.0):
    """One cell on a track-like current (0..30 A held 2–6 s, some regen), R = 2 mΩ, 0.5 mV noise."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    i = _held_current(rng, n, rate_hz, (2, 6),
                      lambda r: r.uniform(0, 30) if r.random() < 0.8 else r.uniform(-10, 0))
    soc = 0.9 - np.cumsum(i) / rate_hz / 3600 / capacity_ah
    v = 3.3 + 0.9 * soc - i * r_ohm + rng.normal(0, 0.5e-3, n)
    return pd.DataFrame({"time_s": t, "pack_voltage_v": v, "pack_current_a": i,
                         "soc": soc + rng.normal(0, 0.002, n)})


def test_reversed_current_sign_is_named(car, track):
    flipped = [t.assign(pack_current_a=-t["pack_current_a"]) for t in
               (track if isinstance(track, list) else [track])]
    fit = fit_pack_resistance(flipped, capacity_ah=car.pack.capacity_ah)
    assert not fit.ls.ok and "current sign looks reversed" in fit.ls.reason
    assert not fit.agreement.agree
    cell = _cell_scale_log()
    fit = fit_pack_resistance(cell.assign(pack_current_a=-cell["pack_current_a"]), capacity_ah=3.0,
                              ls_kwargs={"min_current_std_a": 1.0})
    assert not fit.ls.ok and "current sign looks reversed" in fit.ls.reason


def test_ekf_agreement_can_fail_at_cell_scale():
    """At 2 mΩ the EKF's prior and random walk scale with R: LS and EKF 1 % apart are flagged.
    With the former absolute prior (0.05 Ω) and walk (1e-5 Ω/√s) the same 1 % passed."""
    cell = _cell_scale_log()
    kw = {"capacity_ah": 3.0, "ls_kwargs": {"min_current_std_a": 1.0}}
    fit = fit_pack_resistance(cell, **kw)
    assert fit.ls.ok and fit.kalman.ok and fit.agreement.agree
    assert abs(fit.kalman.value - 2e-3) < 0.01 * 2e-3
    off = compare(fit.ls.replace(value=fit.kalman.value * 1.01), fit.kalman)
    assert off.status is FitStatus.OK and not off.agree
    old = fit_pack_resistance(cell, kf_kwargs={"r_init_std_ohm": 0.05, "q_r_ohm_per_sqrt_s": 1e-5},
                              **kw)
    assert compare(old.ls.replace(value=old.kalman.value * 1.01), old.kalman).agree


def _solver_log(seed=0, r_ohm=0.3, n=15000, rate_hz=50.0, capacity_ah=10.0, noise_v=0.0,
                spikes=()):
    """A pack log stepped as the lap solver steps (``models/solvers/lap.py``): V_k = OCV(SOC_k) −
    I_k·R from ``models.forward.pack``, then SOC −= I_k·dt / Q; OCV 500 + 150·SOC V (a steep
    slope, so a timing error between the SOC state and V shows), currents 0..150 A held 1–4 s;
    +15 V voltage spikes at the ``spikes`` samples."""
    import pandas as pd

    from models.forward import pack as fp

    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    i = _held_current(rng, n, rate_hz, (1, 4), lambda r: r.uniform(0, 150))
    soc = 0.95 - np.r_[0.0, np.cumsum(i[:-1])] / rate_hz / 3600 / capacity_ah
    knots = np.linspace(0.0, 1.0, 11)
    ocv = 500.0 + 150.0 * knots
    v = fp.table_terminal_voltage_v(knots, ocv, soc, i, r_ohm) + rng.normal(0, noise_v, n)
    v[list(spikes)] += 15.0
    return (pd.DataFrame({"time_s": t, "pack_voltage_v": v, "pack_current_a": i, "soc": soc}),
            OcvCurve(knots, ocv))


def test_ekf_soc_state_is_where_its_voltage_is():
    """Noise-free, with the true OCV and capacity: the EKF's R is unbiased. Its SOC state used
    to be stepped to each block's END while the block-mean V is at the block's mean time: that
    half-block (0.1 s) lag read as R low by dOCV/dSOC·0.1 s/(3600·Q) = 4.2e-4 Ω (−0.15 %)."""
    from calibration.pack_resistance import track_pack_resistance_kf

    df, ocv = _solver_log()
    kf, _ = track_pack_resistance_kf(df, ocv=ocv, capacity_ah=10.0, r_init_ohm=0.3,
                                     meas_std_v=0.01)
    assert kf.ok, kf.reason
    # what is left is the trapezoidal coulomb count's half sample against the solver's step
    # (150 V · 0.01 s / 36000 As = 4e-5 Ω)
    assert abs(kf.value - 0.3) < 5e-4 * 0.3, kf.value


def test_voltage_spikes_are_the_injected_ones():
    from calibration.pack_resistance import voltage_spikes

    spikes = [14, 3000, 3001, 9000, 14990]
    df, _ = _solver_log(seed=1, noise_v=0.4, spikes=spikes)
    flagged = voltage_spikes(df["pack_voltage_v"].to_numpy(), df["pack_current_a"].to_numpy(),
                             0.3)
    assert np.flatnonzero(flagged).tolist() == spikes


def test_a_spike_before_the_gate_has_a_scale_does_not_lock_the_filter(monkeypatch):
    """A +15 V spike in the first block, while the prior std of R is R itself (the gate cannot
    yet tell it from a wrong R): dropped per sample, the filter gates no block and recovers R.
    Absorbed (the per-sample filter switched off), it sets SOC and R wrong and the gate then
    refuses dozens of good blocks (serially correlated innovations, std error inflated)."""
    from calibration import pack_resistance as pr

    df, ocv = _solver_log(seed=2, noise_v=0.4, spikes=[6, 5000])
    kw = {"ocv": ocv, "capacity_ah": 10.0, "r_init_ohm": 0.3, "meas_std_v": 0.13}
    kf, _ = pr.track_pack_resistance_kf(df, **kw)
    assert kf.diagnostics["voltage_spikes"] == 2
    assert kf.diagnostics["gated_blocks"] == 0
    check(kf, 0.3)
    monkeypatch.setattr(pr, "voltage_spikes", lambda v, i, r, **_: np.zeros(v.size, bool))
    locked, _ = pr.track_pack_resistance_kf(df, **kw)
    assert locked.diagnostics["gated_blocks"] > 20
    assert locked.std_error > 2 * kf.std_error
