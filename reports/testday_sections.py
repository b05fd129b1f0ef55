"""The sections of a test-day report, rendered from what the report read
(:mod:`reports.testday_inputs`), computed (:mod:`reports.testday_compute`) and the estimates
the report stage ran (the lap-band tuning, its hold-out validation): each returns
``(html, metrics)``. Every string that comes from a log, a YAML, the catalog or a calibration
result goes through ``html.escape`` (``_e``). The document around them:
:mod:`reports.testday_report`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from models.params import Vehicle
from reports import lap_band, lap_energy, lap_segments, lost_torque, points_row, reality
from reports.html import e as _e
from reports.html import fig as _fig
from reports.html import img_bytes as _img_bytes
from reports.html import missing as _missing
from reports.html import num as _num
from reports.html import table as _table
from reports.testday_compute import BandOutcome, EnergyOutcome, previous_day_prediction
from reports.testday_inputs import IngestTables, MissingInput, ReportInputs


def section_testday(inp: ReportInputs, attrs: dict | None) -> tuple[str, dict]:
    if not attrs:
        return _missing("test-day attributes", "no catalog row and no processed run"), {}
    keys = ["date", "venue", "vehicle", "ambient_temp_c", "air_density_kgpm3", "notes"]
    rows = [[k, attrs.get(k)] for k in keys if k in attrs]
    return _table(["attribute", "value"], rows, "kv"), {}


def section_reality(inp: ReportInputs, summaries: dict) -> tuple[str, dict]:
    if not summaries:
        raise MissingInput(f"no simulate outputs under {Path(inp.sim_root) / inp.testday / 'sim'}")
    rows = reality.reality_table(summaries)
    unc = reality.load_uncertainty(inp.sim_root, inp.testday)
    start = (inp.calibration or {}).get("design_vehicle") or inp.vehicle or "design"

    def sigma(r):
        return (unc.get(r.key) or {}).get("std")

    def top(r):
        c = (unc.get(r.key) or {}).get("contributions") or {}
        return next(iter(c), None) if sigma(r) else None

    tab = _table(["metric", "event", "unit", f"{start} (expectation)", "calibrated (reality)",
                  "± 1σ from the fits", "largest contributor", "Δ", "Δ %",
                  "guide's WR-217e Δ %"],
                 [[r.label, r.event, r.unit, r.design, r.calibrated, sigma(r), top(r), r.delta,
                   None if r.delta_pct is None else round(r.delta_pct, 2),
                   None if r.guide_pct is None else round(r.guide_pct, 1)] for r in rows])
    effects = "".join(f"<li>{_e(t)}</li>" for t in reality.effects_text(rows)
                      + reality.endurance_verdict(summaries))
    missing = [f"{k}/{ev}" for k in reality.KINDS for ev in reality.EVENTS
               if ev not in summaries.get(k, {})]
    note = (f'<p class="missing">No simulate output for: {_e(", ".join(missing))}</p>'
            if missing else "")
    base = ""
    if start.startswith("calibrated/"):
        base = (f"<p>This day's calibration started from {_e(start)}, an earlier day's calibrated "
                "car: the expectation column is that car, so the table shows what changed since "
                "that day (reports/trend/ has every day's estimates side by side)."
                "</p>")
    points_html, points = points_row.points_section(inp.sim_root, inp.testday, summaries, unc)
    body = (f"{base}{tab}{points_html}<h3>Effects on the vehicle</h3><ul>{effects}</ul>{note}"
            "<p>Δ = calibrated − design; Δ % relative to design. Peak tire torque is "
            "F<sub>x</sub>·r<sub>tire</sub>, the largest of the four tires. ± 1σ: the "
            "calibrated car's result moved by each applied fit's standard error (first order, "
            "central differences, fits independent; <code>uncertainty.json</code> of the "
            "simulate stage"
            + ("" if unc else ": not written for this day") + ").</p>")
    metrics = {r.key: {"design": r.design, "calibrated": r.calibrated, "delta": r.delta,
                       "delta_pct": r.delta_pct, "calibrated_std": sigma(r)} for r in rows}
    metrics["points"] = points
    return body, metrics


def section_lost_torque(inp: ReportInputs, design: Vehicle, calibrated: Vehicle
                        ) -> tuple[str, dict]:
    envs = lost_torque.testday_envelopes(inp.processed_root, inp.testday, design, calibrated)
    if not envs:
        raise MissingInput("no dyno runs in the processed test day")
    rows = [[e.motor, e.where, e.run, e.dc_voltage_v, e.peak_design_nm, e.peak_calibrated_nm,
             e.peak_measured_nm, round(e.lost_pct, 1)] for e in envs]
    tab = _table(["motor", "at", "run", "DC link [V]", "design peak [N·m]",
                  "calibrated peak [N·m]", "measured peak [N·m]", "lost from design [%]"], rows)
    figs = "".join(f'<figure>{_fig(lost_torque.plot_envelope(e), f"{e.motor} {e.where}")}'
                   f"<figcaption>{_e(e.run)}: {_e(e.motor)} motor at the "
                   f"{_e(e.where)}</figcaption></figure>" for e in envs)
    q = envs[0].quantile
    text = (f"<p>Measured: {100 * q:g}th percentile of torque per speed bin "
            f"(≥ 20 samples per bin). Design and calibrated envelopes from the motor model "
            "(K<sub>t</sub>·I<sub>max</sub>, peak power, back-EMF) at the run's median DC-link "
            "voltage; at the wheel × gear ratio × transmission efficiency.</p>")
    metrics = {f"{e.motor}_{e.where}": {"peak_design_nm": e.peak_design_nm,
                                        "peak_measured_nm": e.peak_measured_nm,
                                        "lost_pct": e.lost_pct} for e in envs}
    return text + tab + f'<div class="figs">{figs}</div>', metrics


def section_band(inp: ReportInputs, out: BandOutcome) -> tuple[str, dict]:
    body, m = _section_band(inp, out)
    if out.car != "calibrated":
        body = (f'<p class="missing">The day has no calibrated vehicle: the lap sim is the '
                f"{_e(out.car)} (<code>--vehicle</code>), untuned = the design intent.</p>" + body)
        m = {**m, "car": out.car}
    return body, m


def _section_band(inp: ReportInputs, out: BandOutcome) -> tuple[str, dict]:
    b, t, ls, tx = out.band, out.tune, out.lapset, out.tune_apexes
    fig = lap_band.plot_band(b, ls, t.sim_before_mps, t.sim_after_mps,
                             title=f"{out.run}: {b.n_laps} flying laps")
    mean_lap_s = float(np.mean(ls.lap_times_s))
    scores = _table(["lap", "inside band [% of distance]", "RMS speed error [m/s]",
                     "mean error [m/s]", "max |error| [m/s]", "lap time [s]"],
                    [["measured: mean of the flying laps", None, None, None, None, mean_lap_s]]
                    + [[name, 100 * s["inside_share"], s["rms_error_mps"], s["mean_error_mps"],
                        s["max_abs_error_mps"], s["lap_time_s"]]
                       for name, s in (("lap sim, calibrated, untuned", t.score_before),
                                       ("lap sim, tuned to the mean lap", t.score_after))
                       + ((("lap sim, grip tuned at the apexes", tx.score_after),)
                          if tx is not None else ())])
    tuned = _table(["parameter", "scale, tuned to the mean lap", "std error (indicative)",
                    "scale, grip tuned at the apexes", "std error (indicative)"],
                   [[k, v, t.scale_std_error.get(k), tx.scales.get(k) if tx else None,
                     tx.scale_std_error.get(k) if tx else None] for k, v in t.scales.items()])
    values = _table(["vehicle field", "calibrated", "tuned to the mean lap",
                     "grip tuned at the apexes"],
                    [[k, t.initial_values[k], t.values[k],
                      tx.values.get(k, t.initial_values[k]) if tx else None] for k in t.values])
    n_corners = sum(s.kind == "corner" for s in out.segment_list)
    extremes_text = ("<p>Grip tuned at the apexes: the grip scale alone (drag kept) fitted so "
                     f"the sim's slowest speed in each of the {n_corners} corners matches the "
                     "mean lap's, wherever in the corner each falls — where a driver who reaches "
                     "the limit is at the car's grip, whatever they do on entry and exit. Where "
                     "it differs from the whole-lap tuning, the whole-lap grip is absorbing the "
                     "driver; the dashed line is the whole-lap tuning (the guide's).</p>"
                     if tx is not None else "")
    laps = _table(["lap", "lap time [s]", "integrated length [m]"],
                  [[lp, lt, ll] for lp, lt, ll in zip(ls.laps, ls.lap_times_s, ls.lap_lengths_m,
                                                                    strict=True)])
    limit = (f"{inp.band_software_limit_w / 1e3:g} kW software power limit"
             if inp.band_software_limit_w is not None else "the vehicle's own power limit")
    text = (f"<p>Band: {_e(b.definition)}, on a {_e(f'{ls.lap_length_m / b.distance_m.size:.3g}')}"
            f" m grid; each lap's distance ∫v dt scaled to the mean lap length "
            f"{_e(f'{ls.lap_length_m:.1f}')} m. Laps excluded at ingest (out/in laps, slower than 107 % "
            f"of the median, pit stops, gaps, testday.yaml exclude_laps) are not used (metrics.json "
            f"laps_used / laps_not_used). Lap sim: flying lap "
            f"of the calibrated vehicle ({_e(limit)}, SOC {_num(out.soc_used, 3)} "
            f"({_e(out.soc_source)}); logged mean SOC of the flying laps "
            f"{_num(out.soc_logged, 3)}) on the track built from the mean lap "
            f"(speed and yaw rate, {'closed' if out.course == 'closed' else 'driven as an open course'}). "
            "Tuning: bounded least squares on the speed error "
            f"({t.lap_solves} lap solves; {_e(t.status)})</p>"
            + ("" if out.course == "closed" else
               f'<p class="missing">The driven line does not close, so the lap sim drives it as an '
               f"open course from the mean lap's start speed: {_e(out.course)}</p>"))
    seg_body, seg_metrics = section_segments(out)
    body = (f"{_fig(fig, 'lap speed band')}{text}{scores}<h3>Tuned parameters</h3>{tuned}"
            f"{values}{extremes_text}{seg_body}<details><summary>Laps used</summary>{laps}"
            "</details>")
    metrics = {"run": out.run, "n_laps": b.n_laps, "k_sigma": b.k_sigma,
               "lap_length_m": ls.lap_length_m,
               "inside_share_before": t.score_before["inside_share"],
               "inside_share_after": t.score_after["inside_share"],
               "rms_error_mps_before": t.score_before["rms_error_mps"],
               "rms_error_mps_after": t.score_after["rms_error_mps"],
               "mean_lap_time_s": mean_lap_s, "sim_soc": out.soc_used,
               "logged_mean_soc": out.soc_logged,
               "sim_lap_time_s_before": t.score_before["lap_time_s"],
               "sim_lap_time_s_after": t.score_after["lap_time_s"],
               "tuned_scales": t.scales, "tuned_values": t.values, "lap_solves": t.lap_solves,
               "segments": seg_metrics, "course": out.course,
               **lap_band.laps_used_record(inp.testday, out.run, out.laps_meta, ls)}
    if tx is not None:
        metrics["grip_at_apexes"] = {"tuned_scales": tx.scales, "tuned_values": tx.values,
                                  "inside_share": tx.score_after["inside_share"],
                                  "rms_error_mps": tx.score_after["rms_error_mps"],
                                  "sim_lap_time_s": tx.score_after["lap_time_s"],
                                  "lap_solves": tx.lap_solves}
    return body, metrics


def section_holdout(inp: ReportInputs, out: BandOutcome, res, design: Vehicle | None = None
                    ) -> tuple[str, dict]:
    """Out of sample: the lap sim tuned on some laps, scored on the others
    (``calibration.lap_band_holdout``, run by the report stage: ``res``); the held-out figures
    beside the in-sample ones; an earlier day's calibration on this day's laps where the day
    started from one (simulated here: ``previous_day_prediction``)."""
    m = res.summary()
    t = out.tune
    pct = 100.0
    rows = [["in sample: tuned to all laps, scored on their band (the figure above)",
             pct * t.score_after["inside_share"], t.score_after["rms_error_mps"], None],
            ["in sample: tuned on each fold's training laps, scored on their band",
             pct * m["inside_share_in_sample"], m["rms_error_mps_in_sample"], None],
            ["held out: tuned on the training laps, scored on the held-out laps' band",
             pct * m["inside_share_heldout"], m["rms_error_mps_heldout"],
             pct * m["lap_coverage_heldout"]],
            ["held out, untuned sim (track from the training laps)",
             pct * m["inside_share_heldout_untuned"], m["rms_error_mps_heldout_untuned"], None]]
    prev = previous_day_prediction(inp, out, design)
    if prev is not None:
        m["previous_day"] = prev
        label = (f"earlier day's calibration ({prev['vehicle']}, untuned) on all of this "
                 "day's laps")
        rows.append([label, pct * prev["inside_share"], prev["rms_error_mps"], None])
    tab = _table(["lap sim", "inside band [% of distance]", "RMS speed error [m/s]",
                  "held-out lap samples inside the training band [%]"], rows)
    folds = _table(["fold", "tuned on laps", "held out", "scales",
                    "inside, in sample [%]", "inside, held out [%]", "RMS in sample [m/s]",
                    "RMS held out [m/s]"],
                   [[i, ", ".join(map(str, f["train_laps"])), ", ".join(map(str, f["test_laps"])),
                     ", ".join(f"{k} {v:.4f}" for k, v in f["scales"].items()),
                     pct * f["inside_share_in_sample"], pct * f["inside_share_heldout"],
                     f["rms_error_mps_in_sample"], f["rms_error_mps_heldout"]]
                    for i, f in enumerate(m["folds"])])
    text = (f"<p>{_e(res.scheme)}. Each fold's band, rebuilt track and tuning come from its "
            "training laps only; the held-out laps are put on the training grid by fraction of "
            "the lap. <b>Held-out band coverage</b>: share of distance where the sim tuned on "
            "the training laps lies inside the band (mean ± "
            f"{inp.k_sigma:g}σ) of the held-out laps, averaged over the folds; RMS of the tuned "
            "sim against the held-out mean lap (root mean square over the folds). These are the "
            "figures to quote: the in-sample ones score the tuning on the laps it was fitted to. "
            "A held-out band of a few laps has a noisier mean and σ than the band of all laps, "
            "so part of the drop is the held-out band's sampling noise. Last column: share of "
            "the held-out laps' samples inside the training band (is the band a prediction "
            f"interval for new laps?). {m['lap_solves']} lap solves.</p>")
    return (f"{tab}{text}<details><summary>Folds ({m['n_folds']})</summary>{folds}</details>", m)



def section_energy(out: BandOutcome, energy: EnergyOutcome) -> tuple[str, dict]:
    """Logged vs simulated terminal energy, Wh/km and SOC used per flying lap and per session
    (``reports.lap_energy``; computed by ``reports.testday_compute.energy_outcome``)."""
    cmp, ses, veh = energy.comparison, energy.session, energy.vehicle
    p_log, limit = energy.logged_peak_power_w, energy.power_limit_w
    rows = [[r["lap"], r["logged_lap_time_s"], r["sim_lap_time_s"], r["logged_wh"], r["sim_wh"],
             100 * r["energy_rel_error"], r["logged_wh_per_km"], r["sim_wh_per_km"],
             r["logged_soc_start"], r["logged_soc_used"], r["sim_soc_used"],
             100 * r["valid_share"], "yes" if r["compared"] else "no: pack samples flagged"]
            for r in cmp.per_lap()]
    rows.append([f"session (sum of the {ses['n_laps']} compared laps)", None, None,
                 ses["logged_wh"], ses["sim_wh"], 100 * ses["energy_rel_error"],
                 ses["logged_wh_per_km"], ses["sim_wh_per_km"], None, ses["logged_soc_used"],
                 ses["sim_soc_used"], None, None])
    tab = _table(["lap", "lap time logged [s]", "lap time sim [s]", "logged [Wh]", "sim [Wh]",
                  "sim − logged [%]", "logged [Wh/km]", "sim [Wh/km]", "logged SOC at start",
                  "SOC used, logged", "SOC used, sim", "valid V·I samples [%]", "compared"],
                 rows)
    fig = lap_energy.plot_energy(cmp, title=f"{out.run}: energy at the pack terminals per lap")
    flags = "".join(f'<p class="missing">{_e(f)}</p>' for f in cmp.flags)
    text = ("<p>Logged: ∫ V·I dt of <code>pack_voltage_v</code> × <code>pack_current_a</code> "
            "over each flying lap of the band (trapezoid; regen counts negative), distance "
            "∫ v dt, SOC used from the BMS <code>soc</code> at the lap's start and end. "
            "Simulated: the lap solver's flying lap of the band's car (calibrated, "
            f"{_num(limit / 1e3 if limit else None, 3)} kW power limit, regen "
            f"{'on' if veh.regen_enabled else 'off'}) on the track rebuilt from the mean lap "
            "without smoothing (the 3 m smoothing of the band's track reads the apexes tight, "
            "which brakes deeper and costs energy), started at each lap's logged SOC. "
            f"Logged peak terminal power {_num(p_log / 1e3 if p_log else None, 3)} kW. A lap "
            f"with fewer than {100 * lap_energy.MIN_VALID_SHARE:g} % valid V·I samples "
            "(flagged by the plausibility checks, e.g. a pack sagging below its cells' range) is "
            "shown but not compared, nor summed into the session.</p>")
    m = {"session": ses, "per_lap": cmp.per_lap()}
    return f"{flags}{_fig(fig, 'lap energy')}{text}{tab}", m



SEGMENT_COLUMNS = ("segment", "kind", "direction", "start_m", "end_m", "min_radius_m",
                   "measured_mean_s", "measured_std_s", "measured_extreme_speed_mps",
                   "untuned_s", "loss_vs_untuned_s", "untuned_extreme_speed_mps",
                   "tuned_s", "loss_vs_tuned_s", "tuned_extreme_speed_mps")


def section_segments(out: BandOutcome) -> tuple[str, dict]:
    """Where the time goes: the time-slip figure and the per-segment table, with the metrics
    (count, the corner and straight totals, the segment losing most to the tuned sim)."""
    times = out.segments
    fig = lap_segments.plot_time_slip(out.lapset, out.sims_mps, [t.segment for t in times],
                                      title="time slip: mean of the flying laps vs the lap sim")
    rows = [[t.segment.name, t.segment.kind + (f" ({t.segment.direction})"
                                               if t.segment.direction else ""),
             t.segment.start_m, t.segment.end_m, t.segment.min_radius_m, t.measured_mean_s,
             t.measured_std_s, t.sim_s["tuned"], t.loss_s("tuned"), t.loss_s("untuned"),
             t.measured_extreme_speed_mps, t.sim_extreme_speed_mps["tuned"]] for t in times]
    table = _table(["segment", "kind", "from [m]", "to [m]", "min radius [m]",
                    "measured [s]", "σ over laps [s]", "tuned sim [s]",
                    "measured − tuned [s]", "measured − untuned [s]",
                    "apex / top speed measured [m/s]", "apex / top speed tuned [m/s]"], rows)
    worst = max(times, key=lambda t: t.loss_s("tuned"))
    tx = out.tune_apexes  # its sims run on the unsmoothed rebuild, where the apex κ is right
    apex = ({"untuned": lap_segments.apex_speed_ratio(out.segment_list, out.band.mean_mps,
                                                      tx.sim_before_mps),
             "grip_at_apexes": lap_segments.apex_speed_ratio(out.segment_list, out.band.mean_mps,
                                                             tx.sim_after_mps)}
            if tx is not None else {})
    by_kind = {k: {sim: float(sum(t.loss_s(sim) for t in times if t.segment.kind == k))
                   for sim in ("untuned", "tuned")} for k in ("corner", "straight")}
    text = ("<p>Segments from the mean lap's curvature (corner: radius below 60 m, smoothed over "
            "5 m; esses split where the curvature changes sign). Time per segment from ds / v on "
            "the band grid; the measured time is the mean of the flying laps, so the segments "
            "sum to the mean lap time. Loss &gt; 0: the car is slower there than the sim. "
            f"Corners: {_num(by_kind['corner']['tuned'], 3)} s against the tuned sim "
            f"({_num(by_kind['corner']['untuned'], 3)} s untuned); straights: "
            f"{_num(by_kind['straight']['tuned'], 3)} s ({_num(by_kind['straight']['untuned'], 3)}"
            f" s). Largest loss: {_e(worst.segment.name)}, {_num(worst.loss_s('tuned'), 3)} s. "
            "Table: <code>segments.csv</code>.</p>"
            + (f"<p>Apex speeds, (measured / sim)² over {apex['untuned']['n']} corners (1: the "
               "sim corners as fast as the laps; in a grip-limited corner v² ∝ μ, so below 1 is "
               "slower through the apexes than the sim's grip allows, whatever the driver does "
               "on entry and exit; sims on the track rebuilt without smoothing): against the "
               f"untuned sim median {_num(apex['untuned']['median'], 4)} (quartiles "
               f"{_num(apex['untuned']['q25'], 4)}–{_num(apex['untuned']['q75'], 4)}), against "
               "the grip tuned at the apexes "
               f"{_num(apex['grip_at_apexes']['median'], 4)}.</p>" if apex else ""))
    body = (f"<h3>Where the time goes</h3>{_fig(fig, 'time slip')}{text}"
            f"<details><summary>Segments ({len(times)})</summary>{table}</details>")
    metrics = {"n": len(times), "loss_s": by_kind, "apex_speed_ratio_sq": apex,
               "largest_loss": {"segment": worst.segment.name,
                                "loss_vs_tuned_s": worst.loss_s("tuned")}}
    return body, metrics


def segments_frame(out: BandOutcome) -> pd.DataFrame:
    return pd.DataFrame(lap_segments.rows(out.segments), columns=list(SEGMENT_COLUMNS))


VELOCITY_COLUMNS = ("distance_m", "mean_mps", "lower_mps", "upper_mps", "sim_mps",
                    "sim_untuned_mps")


def velocity_frame(out: BandOutcome) -> pd.DataFrame:
    b, t = out.band, out.tune
    cols = (b.distance_m, b.mean_mps, b.lower_mps, b.upper_mps, t.sim_after_mps, t.sim_before_mps)
    return pd.DataFrame(dict(zip(VELOCITY_COLUMNS, cols, strict=True)))


def section_fits(inp: ReportInputs, cal: dict) -> tuple[str, dict]:
    fits = cal.get("fits") or {}
    rows = []
    for name, f in fits.items():
        ci = f.get("ci") or [None, None]
        rows.append([name, f.get("value"), f.get("unit"), ci[0], ci[1], f.get("std_error"),
                     f.get("residual_rms"), f.get("n_samples"), f.get("status"),
                     f.get("reason"), f.get("applied"), f.get("method")])
    tab = _table(["parameter", "value", "unit", "CI low", "CI high", "std error", "residual RMS",
                  "samples", "status", "reason", "applied", "method"], rows, "fits")
    over = _table(["vehicle field", "calibrated value"],
                  [[k, v] for k, v in (cal.get("overrides") or {}).items()])
    fig_dir = Path(inp.calibrated_root) / inp.testday / "fits"
    diags = []
    for name, f in fits.items():
        png = fig_dir / f"{name}.png"
        if png.is_file() and png.parent == fig_dir:
            diags.append(f"<details><summary>{_e(name)} — {_e(f.get('status'))}"
                         f"{': ' + _e(f.get('reason')) if f.get('reason') else ''}</summary>"
                         f"{_img_bytes(png.read_bytes(), name)}</details>")
    metrics = {}
    for name, f in fits.items():
        v = f.get("value")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        metrics[name] = {"value": float(v), "std_error": f.get("std_error"),
                         "ok": f.get("status") == "ok"}
    body = (f"{tab}<h3>Applied to the calibrated vehicle</h3>{over}"
            f"<h3>Diagnostics</h3>{''.join(diags) or _missing('fit plots', fig_dir)}")
    return body, metrics


def section_pulse(inp: ReportInputs, cal: dict) -> tuple[str, dict]:
    """The guide's "pulse performance vs pulse time": the controllers' current sustained vs pulse
    time (from the current-limit fit) and the cells' pulse resistance vs pulse duration (from the
    cell ECM), as the calibrate stage stored them (figures in ``fits/``, values in calibration.json)."""
    fits = cal.get("fits") or {}
    fig_dir = Path(inp.calibrated_root) / inp.testday / "fits"
    parts, metrics = [], {}
    for name in ("front.motor.phase_current_limit_a", "rear.motor.phase_current_limit_a",
                 "cell.pulse_performance"):
        png = fig_dir / f"{name}.png"
        if png.is_file():
            parts.append(f"<h3>{_e(name)}</h3>{_img_bytes(png.read_bytes(), name)}")
    rows = []
    for name, f in fits.items():
        if name.startswith("cell.pulse_resistance_ohm."):
            direction, dur = name.split(".")[2], name.split(".", 3)[3]
            rows.append([direction, dur, f.get("value"), f.get("std_error"), f.get("status"),
                         f.get("reason")])
            if f.get("status") == "ok":
                metrics[f"{direction}_{dur}"] = f.get("value")
    if rows:
        parts.append("<h3>Cell pulse resistance vs pulse duration</h3>" + _table(
            ["direction", "pulse", "R [Ω]", "std error", "status", "reason"], rows))
    for key in ("front.motor.phase_current_limit_a", "rear.motor.phase_current_limit_a",
                "front.motor.continuous_current_a", "rear.motor.continuous_current_a"):
        f = fits.get(key) or {}
        if f.get("status") == "ok":
            metrics[key] = f.get("value")
    if not parts:
        raise MissingInput("no controller current-limit curve and no cell pulse record on this day")
    return "".join(parts), metrics


def section_comparisons(cal: dict) -> str:
    comps = cal.get("comparisons") or {}
    if not comps:
        return _missing("comparisons", "the calibration compared no estimates")
    rows = [[k, c.get("a"), c.get("b"), c.get("difference"), c.get("std_error"), c.get("z"),
             c.get("agree"), c.get("reason")] for k, c in comps.items()]
    return _table(["comparison", "a", "b", "a − b", "std error", "z", "agree", "reason"], rows)


def section_ingest(tables: IngestTables) -> tuple[str, dict]:
    runs, probs, chans, laps = tables.runs, tables.problems, tables.channels, tables.laps
    quality = [[r[2], r[4], r[1].removeprefix("qc_"), r[3], r[5], r[6], r[7]] for r in probs
               if str(r[1]).startswith("qc_")]  # plausibility findings (ingest/plausibility.py)
    body = ("<h3>Runs</h3>" + _table(["run", "kind", "motor", "corner", "measured at", "gear",
                                      "session", "samples", "duration [s]", "rate [Hz]"],
                                     [list(r) for r in runs])
            + f"<h3>Data quality ({len(quality)})</h3>"
            + (_table(["run", "channel", "rule", "file", "first row", "row kind", "finding"], quality,
                      "quality") + "<p>Flagged samples are kept in the processed runs (qc__ mask "
               "columns) and excluded from every fit.</p>" if quality
               else "<p>No implausible values found (range, rate, frozen, non-finite, time gaps).</p>")
            + f"<h3>Problems ({len(probs)})</h3>"
            + (_table(["severity", "code", "run", "file", "channel", "row", "row kind",
                       "message"], [list(r) for r in probs], "problems") if probs
               else "<p>No ingest problems recorded.</p>")
            + "<h3>Laps</h3>" + _table(["run", "lap", "lap time [s]", "out lap", "in lap",
                                        "method"], [list(r) for r in laps])
            + "<details><summary>Channels</summary>"
            + _table(["run", "channel", "unit", "source file", "source name", "source unit",
                      "conversion", "valid", "samples"], [list(r) for r in chans])
            + "</details>")
    counts: dict[str, int] = {}
    for p in probs:
        counts[str(p[0])] = counts.get(str(p[0]), 0) + 1
    return body, {"problems": counts, "runs": len(runs), "data_quality": len(quality)}

