"""Motor torque constant Kt [Nm/A] from dyno runs.

Model on the steady, unsaturated samples: ``T_shaft = Kt · I_phase + T0`` (``T0`` the friction
offset, optional), fitted by Huber-loss least squares in cvxpy
(:func:`calibration.robust_regression.huber_regression`). Wheel-hub runs are converted with
``T_shaft = T_wheel / (N · η)`` only when η is known; with η unknown the fit identifies only
``Kt · η`` and says so.

Exclusion rules (all stated in ``diagnostics["rules"]``):

* transient: ``calibration.runs.steady_mask`` (|dI/dt| > 200 A/s or |dω/dt| > 50 rad/s², widened by
  0.05 s);
* saturation, commanded > delivered: ``torque_cmd_nm / kt_design − Ī > max(5 A, 2 % · I_req)``
  with Ī the 0.1 s moving average of the current
  (needs ``torque_cmd_nm`` and ``kt_design_nm_per_a``);
* saturation, plateau (only when there is no torque command to compare with): when the current
  spends ≥ 0.2 s within ``saturation_margin_a`` of its 99.5th percentile, samples above
  ``plateau − saturation_margin_a`` are excluded;
* ``|I| < min_current_a`` and, if given, ``I > max_current_a``.

Errors in the regressor: the slope is divided by the attenuation var(I)/(var(I) + σ_I²), σ_I
the current noise from successive differences of the used samples (``eiv_correction``).

Uncertainty: Huber M-estimator covariance with AR(1) inflation (robust_regression docstring);
CI two-sided Student t at ``ci_level``. For converted wheel runs the relative std error of η is
added in quadrature.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from calibration.identifiability import max_abs_correlation, residual_structure
from calibration.results import FitResult, FitStatus, not_observed, t_interval
from calibration.robust_regression import huber_regression
from calibration.runs import RPM_TO_RADPS, DynoRun, as_runs, column, require, steady_mask

UNIT = "Nm/A"


def plateau_level(t_s: np.ndarray, current_a: np.ndarray, *, margin_a: float,
                  min_plateau_s: float = 0.2, quantile: float = 0.995) -> float | None:
    """Current of the top plateau [A], or None when the current never dwells at its top.

    The level is the ``quantile`` of the current; a plateau exists when the samples within
    ``margin_a`` of it span at least ``min_plateau_s`` of (summed) sample time.
    """
    if current_a.size < 5:
        return None
    level = float(np.quantile(current_a, quantile))
    near = np.abs(current_a - level) <= margin_a
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 0.0
    if near.sum() * dt < min_plateau_s:
        return None
    return float(np.median(current_a[near]))


def saturation_mask(run: DynoRun, *, kt_design_nm_per_a: float | None, margin_a: float = 5.0,
                    rel_margin: float = 0.02, min_plateau_s: float = 0.2
                    ) -> tuple[np.ndarray, dict[str, Any]]:
    """True where the controller limits the current (both rules of the module docstring)."""
    df = run.data
    t = column(df, "time_s")
    i = column(df, "phase_current_a")
    sat = np.zeros(i.size, bool)
    info: dict[str, Any] = {"commanded_rule": False, "plateau_a": None}
    if kt_design_nm_per_a and "torque_cmd_nm" in df.columns and df["torque_cmd_nm"].notna().any():
        cmd = np.nan_to_num(column(df, "torque_cmd_nm"), nan=0.0)
        i_req = cmd / kt_design_nm_per_a
        # decide on the 0.1 s moving average: selecting on the noisy current itself would keep
        # the samples with positive current noise near the limit and bias Kt low
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        i_s = pd.Series(i).rolling(max(1, int(round(0.1 / dt))), center=True,
                                   min_periods=1).mean().to_numpy()
        sat |= (i_req - i_s) > np.maximum(margin_a, rel_margin * np.abs(i_req))
        info["commanded_rule"] = True
    if not info["commanded_rule"]:  # no command to compare with: fall back to the plateau
        lvl = plateau_level(t, i, margin_a=margin_a, min_plateau_s=min_plateau_s)
        if lvl is not None and lvl > margin_a:
            sat |= i >= lvl - margin_a
            info["plateau_a"] = lvl
    return sat, info


def fit_torque_constant(runs: Any, *, meta: dict | None = None,
                        kt_design_nm_per_a: float | None = None, fit_offset: bool = True,
                        saturation_margin_a: float = 5.0, saturation_rel_margin: float = 0.02,
                        min_current_a: float = 5.0, max_current_a: float | None = None,
                        max_di_dt_a_per_s: float = 200.0, max_dw_dt_radps2: float = 50.0,
                        settle_s: float = 0.05, min_samples: int = 50,
                        min_current_span_a: float = 20.0, kt_bounds: tuple[float, float] = (0.0, 5.0),
                        max_correlation: float = 0.995, max_relative_se: float = 0.05,
                        eiv_correction: bool = True, ci_level: float = 0.95,
                        name: str = "motor.kt_nm_per_a") -> FitResult:
    """Fit Kt [Nm/A] by ``T_shaft = Kt · I + T0`` (Huber loss) over steady, unsaturated samples.

    ``runs``: a DataFrame (with ``meta``), a :class:`DynoRun` or a sequence of them (one motor).
    """
    runs_ = as_runs(runs, meta)
    n_total = sum(len(r.data) for r in runs_)
    xs, ys, used, eta_rel = [], [], [], []
    notes: list[str] = []
    confounded: list[DynoRun] = []
    sat_info = []
    has_direct = any(r.measured_at == "shaft" or r.transmission_efficiency for r in runs_)
    counts = {"rows": n_total, "transient": 0, "saturated": 0, "current_range": 0}
    for run in runs_:
        df = run.data
        missing = require(df, ["time_s", "phase_current_a", "shaft_torque_nm"])
        n = len(df)
        if missing:
            notes.append(f"run {run.name!r} lacks {missing}")
            xs.append(np.full(n, np.nan)); ys.append(np.full(n, np.nan))
            used.append(np.zeros(n, bool)); eta_rel.append(np.zeros(n))
            continue
        t = column(df, "time_s")
        i = column(df, "phase_current_a")
        tq = column(df, "shaft_torque_nm")
        w = column(df, "motor_speed_rpm") * RPM_TO_RADPS if "motor_speed_rpm" in df else None
        steady, _ = steady_mask(t, i, w, max_di_dt_a_per_s=max_di_dt_a_per_s,
                                max_dw_dt_radps2=max_dw_dt_radps2, settle_s=settle_s)
        sat, info = saturation_mask(run, kt_design_nm_per_a=kt_design_nm_per_a,
                                    margin_a=saturation_margin_a, rel_margin=saturation_rel_margin)
        sat_info.append({"run": run.name, **info})
        rng_ok = np.abs(i) >= min_current_a
        if max_current_a is not None:
            rng_ok &= i <= max_current_a
        ok = steady & ~sat & rng_ok & np.isfinite(i) & np.isfinite(tq)
        counts["transient"] += int((~steady).sum())
        counts["saturated"] += int((steady & sat).sum())
        counts["current_range"] += int((steady & ~sat & ~rng_ok).sum())
        rel = 0.0
        if run.measured_at == "wheel":
            if run.transmission_efficiency:
                tq = tq / (run.gear_ratio * run.transmission_efficiency)
                rel = run.transmission_efficiency_std / run.transmission_efficiency
            else:
                confounded.append(run)
                tq = tq / run.gear_ratio  # = Kt·η·I: fitted only when nothing better exists
                if has_direct:
                    ok = np.zeros(n, bool)
        xs.append(i); ys.append(tq); used.append(ok); eta_rel.append(np.full(n, rel))
    x = np.concatenate(xs) if xs else np.zeros(0)
    y = np.concatenate(ys) if ys else np.zeros(0)
    mask = np.concatenate(used) if used else np.zeros(0, bool)
    rel_eta = np.concatenate(eta_rel) if eta_rel else np.zeros(0)
    rules = {"max_di_dt_a_per_s": max_di_dt_a_per_s, "max_dw_dt_radps2": max_dw_dt_radps2,
             "settle_s": settle_s, "saturation_margin_a": saturation_margin_a,
             "saturation_rel_margin": saturation_rel_margin, "min_current_a": min_current_a,
             "max_current_a": max_current_a, "kt_design_nm_per_a": kt_design_nm_per_a}
    diag: dict[str, Any] = {"rules": rules, "excluded": counts, "saturation": sat_info,
                            "notes": notes}
    common = dict(x=x, y=y, xlabel="phase current [A RMS]", ylabel="shaft torque [Nm]",
                  ci_level=ci_level)
    n_used = int(mask.sum())
    if n_used < min_samples:
        why = (f"only {n_used} steady unsaturated samples of {n_total} (need {min_samples}): "
               f"{counts['transient']} transient, {counts['saturated']} saturated, "
               f"{counts['current_range']} outside the current range")
        if notes:
            why += "; " + "; ".join(notes)
        return not_observed(name, UNIT, why, n_rows=n_total, diagnostics=diag, **common)
    span = float(np.ptp(x[mask]))
    diag["current_span_a"] = span
    cols = [x[mask]] + ([np.ones(n_used)] if fit_offset else [])
    X = np.column_stack(cols)
    lower = [kt_bounds[0]] + ([-np.inf] if fit_offset else [])
    upper = [kt_bounds[1]] + ([np.inf] if fit_offset else [])
    fit = huber_regression(X, y[mask], lower=np.array(lower), upper=np.array(upper))
    kt = float(fit.beta[0])
    se = float(fit.std_errors[0])
    # errors in the regressor: the current sensor noise σ_I (from successive differences of the
    # used samples, 1.4826·MAD(ΔI)/√2) attenuates the slope by var(I)/(var(I)+σ_I²); undo it
    # (method of moments) and scale the std error alike
    lam = 1.0
    if eiv_correction and fit_offset:
        idx = np.flatnonzero(mask)
        pairs = np.diff(idx) == 1
        di = np.diff(x[idx])[pairs]
        sig_i = 1.4826 * float(np.median(np.abs(di - np.median(di)))) / math.sqrt(2) \
            if di.size > 10 else 0.0
        var_i = float(np.var(x[mask]))
        if var_i > 2 * sig_i**2:
            lam = var_i / (var_i - sig_i**2)
        diag_eiv = {"current_noise_a": sig_i, "attenuation_correction": lam}
    else:
        diag_eiv = {"current_noise_a": math.nan, "attenuation_correction": 1.0}
    if lam != 1.0:
        mean_i = float(np.mean(x[mask]))
        fit_beta1 = float(fit.beta[1]) + (kt - kt * lam) * mean_i
        kt, se = kt * lam, se * lam
    else:
        fit_beta1 = float(fit.beta[1]) if fit_offset else 0.0
    rel_e = float(np.mean(rel_eta[mask]))
    if rel_e > 0:
        se = math.hypot(se, kt * rel_e)
    y_model = kt * x + fit_beta1
    residuals = y[mask] - y_model[mask]
    diag.update(diag_eiv)
    diag.update({"offset_nm": fit_beta1,
                 "offset_std_nm": float(fit.std_errors[1]) if fit_offset else 0.0,
                 "solver": fit.solver, "huber_scale_nm": fit.scale, "ar1": fit.ar1,
                 "outlier_fraction": float(1 - fit.inliers.mean())})
    status, reason = FitStatus.OK, ""
    problems = []
    if confounded and not has_direct:
        status = FitStatus.NOT_IDENTIFIABLE
        diag["kt_times_eta_nm_per_a"] = kt
        diag["kt_times_eta_std"] = float(fit.std_errors[0])
        problems.append(f"wheel-hub runs with unknown transmission efficiency: Kt and η are "
                        f"confounded (fitted Kt·η = {kt:.4g} ± {fit.std_errors[0]:.2g} Nm/A)")
    elif confounded:
        notes.append(f"ignored wheel-hub runs with unknown η: {[r.name for r in confounded]}")
    if fit.at_lower[0] or fit.at_upper[0]:
        problems.append(f"Kt on its bound {kt_bounds}")
    if fit_offset:
        corr, _ = max_abs_correlation(fit.correlation, 0)
        diag["corr_kt_offset"] = corr
        if corr > max_correlation:
            problems.append(f"Kt and friction offset correlated |ρ| = {corr:.4f} > "
                            f"{max_correlation} (current span {span:.1f} A)")
    if span < min_current_span_a:
        problems.append(f"current span of used samples {span:.1f} A < {min_current_span_a} A")
    if kt > 0 and se / kt > max_relative_se:
        problems.append(f"relative std error {se / kt:.1%} > {max_relative_se:.0%}")
    sc = residual_structure(residuals, x[mask], y_model[mask])
    diag["structure"] = sc
    if sc.flagged:
        problems.append(sc.describe("Nm"))
    if problems:
        status = FitStatus.NOT_IDENTIFIABLE
        reason = "; ".join(problems)
    confounded_only = diag.get("kt_times_eta_nm_per_a") is not None
    value = math.nan if confounded_only else kt  # the product is in diagnostics, not a Kt
    return FitResult(name=name, value=value, unit=UNIT, status=status, reason=reason,
                     std_error=math.nan if confounded_only else se,
                     ci=(math.nan, math.nan) if confounded_only else
                     t_interval(kt, se, fit.dof, ci_level),
                     residual_rms=float(np.sqrt(np.mean(residuals**2))),
                     n_samples=n_used, mask=mask, residuals=residuals,
                     method="Huber M-estimator sandwich covariance with AR(1) inflation; Student-t CI",
                     diagnostics=diag, y_model=y_model, **common)
