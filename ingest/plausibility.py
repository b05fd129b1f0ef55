"""Plausibility of a file's channels at ingest: values that cannot be physical are flagged.

Rules (limits in ``conf/plausibility.yaml``, derived from the test day's vehicle where it has
them, overridable per vehicle and per logger profile; docs/data-schema.md, "Plausibility and
the quality mask"):

* ``non_finite``: ``inf``, ``-inf`` and sentinels (``|v| >= sentinel_abs``, e.g. ``1e308``;
  exact ``sentinels`` of a logger) on any channel, canonical or passed through;
* ``range``: outside ``[min, max]`` of the canonical channel;
* ``rate``: ``|v[k+1] - v[k]| > step + rate * dt`` between finite in-range samples; the sample
  farther from the local median is flagged (a spike is one sample);
* ``frozen``: the same value on consecutive samples for ``frozen_s`` or longer while the car
  moves (zero, a car at rest, never counts);
* ``time_gap``: a gap in the file's time base longer than ``max(factor x median period,
  min_s)``: a problem row only, the samples around it are valid.

Each finding is one warning ``Problem`` per channel and rule (code ``qc_<rule>``) naming the
channel, the number of samples, the file's row ranges, the worst value and the rule. Flagged
samples get a bit in the run's quality mask: a ``uint8`` column ``qc__<channel>`` beside each
channel with at least one flag (bits ``QC_BITS``); raw values are kept.
``ingest.store.load_run(..., quality="mask")`` returns them as NaN.

Size (~590 lines, over the ~500 guideline): one idea, the plausibility rules and their quality
mask; the five rule kinds (non-finite/sentinel, range, rate, frozen, gap) share the limit
resolution from the vehicle and the problem-row builder. A split of limit resolution from rule
evaluation is the next step if it grows.
"""
from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ingest.mapping import MappedFile
from ingest.problems import Problem, error
from ingest.schema import CORNERS

CONFIG_PATH = Path(__file__).resolve().parents[1] / "conf" / "plausibility.yaml"
QC_PREFIX = "qc__"
QC_BITS = {"non_finite": 1, "range": 2, "rate": 4, "frozen": 8}
RULE_KEYS = {"min", "max", "step", "rate", "frozen_s"}
PROFILE_KEYS = {"sentinel_abs", "sentinels", "time_gap", "frozen", "channels"}
MAX_STRETCHES_LISTED = 5
MAX_STRETCHES_KEPT = 50  # in the run metadata


@dataclass
class Limits:
    """The rules in force for one file: per-channel rules, sentinels, time-gap and frozen options."""

    channels: dict[str, dict]
    sentinel_abs: float = 1e30
    sentinels: tuple[float, ...] = ()
    gap_factor: float | None = 10.0
    gap_min_s: float = 0.5
    motion_speed_mps: float = 1.0
    motion_motor_rpm: float = 100.0
    frozen_ignore: tuple[float, ...] = (0.0,)
    sources: dict[str, dict] = field(default_factory=dict)  # channel -> rule -> where it came from

    def rules_for(self, name: str) -> dict | None:
        """Rules of a channel: its own entry, else its per-corner base name's, else None."""
        if name in self.channels:
            return self.channels[name]
        base, _, corner = name.rpartition("_")
        if corner in CORNERS and base in self.channels:
            return self.channels[base]
        return None

    def source_of(self, name: str, rule: str) -> str:
        src = self.sources.get(name) or {}
        if rule in src:
            return src[rule]
        base = name.rpartition("_")[0]
        return (self.sources.get(base) or {}).get(rule, "conf/plausibility.yaml")


# ----------------------------------------------------------------------------------------
# configuration


@functools.lru_cache(maxsize=8)
def _base_config(path: str, mtime_ns: int) -> dict:
    where = f"conf/{Path(path).name}"
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
        if not isinstance(doc, dict):
            raise TypeError("top level must be a mapping")
        for name, rules in (doc.get("channels") or {}).items():
            _check_rules(rules, f"channels.{name}")
        for name, sec in (doc.get("vehicles") or {}).items():
            for ch, rules in ((sec or {}).get("channels") or {}).items():
                _check_rules(rules, f"vehicles.{name}.channels.{ch}")
        _check_rules({"min": doc.get("sentinel_abs")}, "sentinel_abs")
    except (ValueError, TypeError, yaml.YAMLError) as exc:
        raise error("bad_config", f"plausibility limits: {str(exc).splitlines()[0]}", file=where) from None
    return doc


def base_config(path: Path | str = CONFIG_PATH) -> dict:
    """``conf/plausibility.yaml`` parsed (cached while the file is unchanged)."""
    p = Path(path)
    return _base_config(str(p), p.stat().st_mtime_ns)


def _check_rules(rules, where: str) -> None:
    if not isinstance(rules, dict) or set(rules) - RULE_KEYS:
        raise ValueError(f"{where}: must be a mapping of {sorted(RULE_KEYS)}, got {rules!r}")
    for k, v in rules.items():
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise ValueError(f"{where}.{k}: must be a number or null, got {v!r}"
                             + (" (YAML reads 1.0e6 as text: write 1.0e+6)" if isinstance(v, str) else ""))


@functools.lru_cache(maxsize=16)
def _vehicle(name: str):
    # Hydra: imported only when a vehicle is named
    from models.parameter_sets import load_vehicle
    return load_vehicle(name)


VEHICLE_DIR = CONFIG_PATH.parent / "vehicle"


def design_vehicle_name(name: str, raw_root: Path | str | None = None, _depth: int = 0) -> str | None:
    """The design vehicle a name stands for: a calibrated car (``calibrated/<day>``) is followed
    through ``provenance.design_vehicle`` to the config it was fitted from
    (``pipelines.config.root_design_name``; pack layout, motor speed and controller limits are
    design quantities; a fitted, lower current limit must not make the checks stricter).

    When ``calibrated/<day>.yaml`` does not exist yet (a fresh clone's first ingest: that day is
    calibrated after every day is ingested), the chain goes on through ``<raw_root>/<day>/testday.yaml``'s
    ``vehicle:`` (the car that day was run and calibrated from), so a day's limits do not depend on
    the order the pipeline ran in. None when neither resolves (or the chain loops)."""
    try:
        st = (VEHICLE_DIR / f"{name}.yaml").stat()
        stamp = (st.st_mtime_ns, st.st_size)
    except (OSError, ValueError):
        stamp = None
    found = _design_vehicle_name(name, stamp)
    if found is not None or raw_root is None or _depth >= 20 or not name.startswith("calibrated/"):
        return found
    base = _raw_day_vehicle(Path(raw_root), name.split("/", 1)[1])
    return None if base is None or base == name else design_vehicle_name(base, raw_root, _depth + 1)


def _raw_day_vehicle(raw_root: Path, day: str) -> str | None:
    """``vehicle:`` of ``<raw_root>/<day>/testday.yaml`` (through the bounded, validated manifest
    loader), None when that day or its vehicle is absent or the manifest is invalid."""
    from ingest.testday import load_manifest
    if not day or "/" in day or "\\" in day or day.startswith("."):
        return None
    root = raw_root / day
    if not (root / "testday.yaml").is_file():
        return None
    try:
        manifest, _ = load_manifest(root)
    except Exception:  # noqa: BLE001 - an invalid other day: no limits from it (its own ingest says why)
        return None
    return str(manifest.vehicle) if manifest.vehicle else None


@functools.lru_cache(maxsize=64)
def _design_vehicle_name(name: str, stamp) -> str | None:
    """design_vehicle_name, once per process per version (mtime, size) of the named config:
    the chain walk parses YAML (~50 ms a car) and was done twice per run."""
    from models.parameter_sets import root_design_name
    try:
        return root_design_name(name, vehicle_dir=VEHICLE_DIR)
    except (FileNotFoundError, ValueError):
        return None


def vehicle_or_problem(name: str | None, raw_root: Path | str | None = None):
    """(Vehicle or None, info Problem or None) for the test day's ``vehicle:`` name; limits come
    from its design vehicle (``design_vehicle_name``; ``raw_root``: the folder of every test day)."""
    if not name:
        return None, Problem("info", "qc_no_vehicle", "the test day names no vehicle: generic plausibility "
                             "limits only (set `vehicle:` in testday.yaml to check pack, motor and "
                             "controller limits)", file="testday.yaml")
    design = design_vehicle_name(str(name), raw_root)
    if design is None:
        return None, Problem("info", "qc_no_vehicle", f"vehicle {name!r}: no conf/vehicle/{name}.yaml (or its design "
                             "vehicle) yet: generic plausibility limits only", file="testday.yaml")
    try:
        return _vehicle(design), None
    except Exception as exc:  # noqa: BLE001 - an invalid vehicle config: generic limits, said so
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return None, Problem("warning", "qc_no_vehicle", f"vehicle {design!r} (conf/vehicle/{design}.yaml) could "
                             f"not be loaded ({first}): generic plausibility limits only", file="testday.yaml")


def vehicle_limits(vehicle, attrs: dict, margins: dict) -> dict[str, dict]:
    """Ranges derived from a Vehicle (see conf/plausibility.yaml, ``vehicle_margins``)."""
    out: dict[str, dict] = {}
    acc = vehicle.accumulator
    m = {k: float(v) for k, v in (margins or {}).items()}
    if acc is not None:
        ns, npar = acc.cells_series, acc.cells_parallel
        v_lo = ns * min(acc.ocv_v) * (1.0 - m.get("pack_voltage_low", 0.2))
        v_hi = ns * max(acc.ocv_v)
        out["pack_voltage_v"] = {"min": v_lo, "max": v_hi * (1.0 + m.get("pack_voltage_high", 0.1))}
        out["dc_voltage_v"] = {"max": v_hi * (1.0 + m.get("dc_voltage_high", 0.1))}
        mi = 1.0 + m.get("pack_current", 0.25)
        cell_dis = getattr(acc, "cell_max_discharge_current_a", None) or attrs.get("cell_max_discharge_current_a")
        if cell_dis:
            dis = npar * float(cell_dis)
        else:
            p_w = vehicle.power_limit.limit_w if vehicle.power_limit.mode.value == "electrical" else sum(
                (ax.motor.peak_power_w or 0.0) * ax.motors for ax in (vehicle.front, vehicle.rear)
                if ax.driven and ax.motor is not None)
            dis = p_w / v_lo if p_w else None
        if dis:
            chg = npar * acc.cell_max_charge_current_a if acc.cell_max_charge_current_a else dis
            out["pack_current_a"] = {"min": -chg * mi, "max": dis * mi}
            out["dc_current_a"] = {"min": -dis * mi, "max": dis * mi}
    motors = {ax: getattr(vehicle, ax) for ax in ("front", "rear")}
    motors = {ax: a for ax, a in motors.items() if a.driven and a.motor is not None}
    if motors:
        ms = 1.0 + m.get("motor_speed", 0.2)
        mc = 1.0 + m.get("phase_current", 0.25)
        mt = 1.0 + m.get("torque", 0.5)
        per_axle = {}
        for ax, a in motors.items():
            mo = a.motor
            per_axle[ax] = {"motor_speed_rpm": mo.max_speed_rpm * ms, "phase_current_a": mo.phase_current_limit_a * mc,
                            "torque_cmd_nm": mo.kt_nm_per_a * mo.phase_current_limit_a * mt,
                            "shaft_torque_nm": mo.kt_nm_per_a * mo.phase_current_limit_a * mt}
        for ch in ("motor_speed_rpm", "phase_current_a", "torque_cmd_nm"):
            for corner in CORNERS:
                ax = "front" if corner[0] == "f" else "rear"
                if ax in per_axle:
                    lim = per_axle[ax][ch]
                    out[f"{ch}_{corner}"] = {"min": -lim, "max": lim}
        # unsuffixed (dyno, bench): the run's motor, else the larger of the two
        run_axle = attrs.get("motor")
        pick = [per_axle[run_axle]] if run_axle in per_axle else list(per_axle.values())
        for ch in ("motor_speed_rpm", "phase_current_a", "torque_cmd_nm", "shaft_torque_nm"):
            lim = max(p[ch] for p in pick)
            if ch == "shaft_torque_nm" and attrs.get("measured_at") == "wheel":
                lim *= float(attrs.get("gear_ratio") or max(a.gear_ratio for a in motors.values()))
            out[ch] = {"min": -lim, "max": lim}
    return out


def profile_section(profile) -> dict:
    """The ``plausibility:`` section of a logger profile (validated; {} when absent)."""
    path = getattr(profile, "path", None)
    if path is None or not Path(path).is_file():
        return {}
    return _profile_section(str(path), Path(path).stat().st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _profile_section(path: str, mtime_ns: int) -> dict:
    doc = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    sec = doc.get("plausibility") if isinstance(doc, dict) else None
    where = f"conf/logger/{Path(path).name}"
    if sec is None:
        return {}
    if not isinstance(sec, dict) or set(sec) - PROFILE_KEYS:
        raise error("bad_profile", f"plausibility: must be a mapping of {sorted(PROFILE_KEYS)}, got {sec!r}",
                    file=where)
    try:
        for name, rules in (sec.get("channels") or {}).items():
            _check_rules(rules, f"plausibility.channels.{name}")
        _check_rules({"min": sec.get("sentinel_abs")}, "plausibility.sentinel_abs")
        for k in ("time_gap", "frozen"):
            if not isinstance(sec.get(k) or {}, dict):
                raise TypeError(f"plausibility.{k}: must be a mapping, got {sec[k]!r}")
        numbers = [(f"time_gap.{k}", v) for k, v in (sec.get("time_gap") or {}).items()]
        numbers += [("sentinels", v) for v in sec.get("sentinels") or []]
        numbers += [("frozen.ignore_values", v) for v in (sec.get("frozen") or {}).get("ignore_values") or []]
        for k, v in numbers:
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ValueError(f"plausibility.{k}: must be a number, got {v!r}")
    except (ValueError, TypeError) as exc:
        raise error("bad_profile", str(exc), file=where) from None
    return sec


def build_limits(vehicle, attrs: dict, profile=None, vehicle_name: str | None = None,
                 config: dict | None = None) -> Limits:
    """Limits for one file of a run: config, then vehicle-derived, then the config's
    ``vehicles.<name>`` section, then the logger profile's ``plausibility:`` section."""
    cfg = config if config is not None else base_config()
    chans = {k: dict(v) for k, v in (cfg.get("channels") or {}).items()}
    sources = {k: {r: "conf/plausibility.yaml" for r in v} for k, v in chans.items()}

    def layer(extra: dict, where: str):
        for name, rules in extra.items():
            base, _, corner = name.rpartition("_")
            start = chans.get(name) or (chans.get(base) if corner in CORNERS else None) or {}
            chans[name] = {**start, **rules}
            sources.setdefault(name, {}).update({r: where for r in rules})

    vsec = ((cfg.get("vehicles") or {}).get(vehicle_name) or {}) if vehicle_name else {}
    if vehicle is not None:
        va = dict(attrs)
        if vsec.get("cell_max_discharge_current_a"):
            va["cell_max_discharge_current_a"] = vsec["cell_max_discharge_current_a"]
        layer(vehicle_limits(vehicle, va, cfg.get("vehicle_margins") or {}),
              f"vehicle {getattr(vehicle, 'name', None) or vehicle_name}")
    if vsec.get("channels"):
        layer(vsec["channels"], f"conf/plausibility.yaml vehicles.{vehicle_name}")
    # module/cell tests: per-cell limits times the tested module's cells
    ns, npar = attrs.get("cells_series"), attrs.get("cells_parallel")
    if ns and chans.get("cell_voltage_v", {}).get("max") is not None:
        chans["cell_voltage_v"] = {**chans["cell_voltage_v"], "max": chans["cell_voltage_v"]["max"] * float(ns)}
    if npar and chans.get("cell_current_a", {}).get("max") is not None:
        c = chans["cell_current_a"]
        chans["cell_current_a"] = {**c, "max": c["max"] * float(npar),
                                   "min": None if c.get("min") is None else c["min"] * float(npar)}
    psec = profile_section(profile) if profile is not None else {}
    pname = f"conf/logger/{Path(profile.path).name}" if psec else ""
    if psec.get("channels"):
        layer(psec["channels"], pname)
    gap = {**(cfg.get("time_gap") or {}), **(psec.get("time_gap") or {})}
    frz = {**(cfg.get("frozen") or {}), **(psec.get("frozen") or {})}
    return Limits(
        channels=chans, sources=sources,
        sentinel_abs=float(psec.get("sentinel_abs", cfg.get("sentinel_abs", 1e30))),
        sentinels=tuple(float(x) for x in (cfg.get("sentinels") or []) + (psec.get("sentinels") or [])),
        gap_factor=None if gap.get("factor") is None else float(gap["factor"]),
        gap_min_s=float(gap.get("min_s", 0.5)),
        motion_speed_mps=float(frz.get("motion_speed_mps", 1.0)),
        motion_motor_rpm=float(frz.get("motion_motor_rpm", 100.0)),
        frozen_ignore=tuple(float(x) for x in (frz.get("ignore_values") or [])),
    )


def config_sha256(vehicle_name: str | None, config_path: Path | str = CONFIG_PATH,
                  raw_root: Path | str | None = None) -> str:
    """Hash of what the limits depend on (plausibility.yaml, the design vehicle's YAML): part of
    a run's content hash, so changing a limit re-ingests."""
    h = hashlib.sha256(Path(config_path).read_bytes())
    design = design_vehicle_name(str(vehicle_name), raw_root) if vehicle_name else None
    if design is not None:
        h.update(design.encode() + (VEHICLE_DIR / f"{design}.yaml").read_bytes())
    return h.hexdigest()


# ----------------------------------------------------------------------------------------
# checks


@dataclass
class Finding:
    """One channel's samples broken by one rule, as file sample indices."""

    channel: str
    rule: str
    idx: np.ndarray
    worst: float
    limit: str
    lo: float = math.nan  # smallest and largest flagged value
    hi: float = math.nan


def check_file(m: MappedFile, limits: Limits) -> None:
    """Run every rule on a file's channels: problems into ``m.problems``, per-channel uint8 masks
    into ``m.meta['qc']``, findings (for the run metadata) into ``m.meta['qc_findings']``."""
    t = m.time_s
    row_time = m.meta.get("time_base") == "row_index"
    masks: dict[str, np.ndarray] = {}
    findings: list[Finding] = []
    moving = None if row_time else _moving(m.columns, limits)
    for name, v in m.columns.items():
        v = np.asarray(v, dtype=np.float64)
        mask = np.zeros(len(v), np.uint8)
        rules = limits.rules_for(name)
        # non-finite and sentinels
        with np.errstate(invalid="ignore"):
            bad = np.isinf(v) | (np.abs(v) >= limits.sentinel_abs)
        for s in limits.sentinels:
            bad |= v == s
        if bad.any():
            findings.append(_finding(name, "non_finite", bad, v, f"finite, |value| < {limits.sentinel_abs:g}"
                                     + (f", not {list(limits.sentinels)}" if limits.sentinels else "")))
            mask[bad] |= QC_BITS["non_finite"]
        if rules is None:
            if mask.any():
                masks[name] = mask
            continue
        lo, hi = rules.get("min"), rules.get("max")
        if lo is not None or hi is not None:
            with np.errstate(invalid="ignore"):
                out = np.zeros(len(v), bool)
                if lo is not None:
                    out |= v < lo
                if hi is not None:
                    out |= v > hi
            out &= ~bad
            if out.any():
                findings.append(_finding(name, "range", out, v, f"range [{_g(lo)}, {_g(hi)}] "
                                         f"({limits.source_of(name, 'max' if hi is not None else 'min')})",
                                         center=None if lo is None or hi is None else 0.5 * (lo + hi)))
                mask[out] |= QC_BITS["range"]
        if not row_time:
            clean = np.where(mask == 0, v, np.nan) if mask.any() else v  # no copy when nothing is flagged
            step, rate = rules.get("step"), rules.get("rate")
            if step is not None or rate is not None:
                jump = _jumps(t, clean, step or 0.0, rate or 0.0)
                if jump.any():
                    findings.append(_finding(name, "rate", jump, v, f"|Δ| ≤ {_g(step or 0)} + {_g(rate or 0)}/s × Δt "
                                             f"({limits.source_of(name, 'step')})"))
                    mask[jump] |= QC_BITS["rate"]
            fs = rules.get("frozen_s")
            if fs is not None:
                frz = _frozen(t, clean, moving, fs, limits.frozen_ignore)
                if frz.any():
                    findings.append(_finding(name, "frozen", frz, v, f"not constant for ≥ {_g(fs)} s while moving "
                                             f"({limits.source_of(name, 'frozen_s')})"))
                    mask[frz] |= QC_BITS["frozen"]
        if mask.any():
            masks[name] = mask
    gaps = [] if row_time else _time_gaps(t, limits)
    for f in findings:
        m.problems.append(_problem(m, f))
    for a, b in gaps:
        dt = t[b] - t[a]
        m.problems.append(Problem("warning", "qc_time_gap", f"time jumps {dt:.6g} s from {t[a]:.6g} s to {t[b]:.6g} s "
                                  f"({m.row_kind}s {int(m.rows[a])}-{int(m.rows[b])}); rule: gap ≤ max("
                                  f"{_g(limits.gap_factor)} × median period {float(np.median(np.diff(t))):.3g} s, "
                                  f"{_g(limits.gap_min_s)} s)", file=m.file, channel="time_s", row=int(m.rows[a]),
                                  row_kind=m.row_kind))
    m.meta["qc"] = masks
    m.meta["qc_findings"] = [_finding_record(m, f) for f in findings] + [
        {"channel": "time_s", "rule": "time_gap", "file": m.file, "n_samples": 0, "rows": [[int(m.rows[a]),
         int(m.rows[b])]], "worst": float(t[b] - t[a]), "limit": "time gap"} for a, b in gaps]


def _moving(cols: dict, limits: Limits) -> np.ndarray | None:
    """Samples where the car (or a motor) moves; None when no channel tells."""
    with np.errstate(invalid="ignore"):
        if "speed_mps" in cols:
            return np.abs(np.asarray(cols["speed_mps"], float)) > limits.motion_speed_mps
        rpm = [np.abs(np.asarray(v, float)) > limits.motion_motor_rpm for k, v in cols.items()
               if k == "motor_speed_rpm" or k.startswith("motor_speed_rpm_")]
    return np.logical_or.reduce(rpm) if rpm else None


def _jumps(t: np.ndarray, v: np.ndarray, step: float, rate: float) -> np.ndarray:
    """Samples flagged by the rate rule (NaN samples skipped; the sample of each jump farther
    from the median of its 9 finite neighbours is flagged). Memory: two float64 temporaries
    of the channel's length (no copies when every sample is finite)."""
    out = np.zeros(len(v), bool)
    finite = np.isfinite(v)
    if finite.all():
        idx, vc, tc = None, v, t
    else:
        idx = np.flatnonzero(finite)
        vc, tc = v[idx], t[idx]
    del finite
    if len(vc) < 3:
        return out
    d = np.diff(vc)
    np.abs(d, out=d)
    lim = np.diff(tc)
    lim *= rate
    lim += step  # step + rate * dt, as one expression would give it
    big = np.flatnonzero(d > lim)
    del d, lim
    if not len(big):
        return out
    win = np.clip(big[:, None] + np.arange(-4, 6)[None, :], 0, len(vc) - 1)
    med = np.median(vc[win], axis=1)
    first = np.abs(vc[big] - med) > np.abs(vc[big + 1] - med)
    sel = np.where(first, big, big + 1)
    out[sel if idx is None else idx[sel]] = True
    return out


def _frozen(t, v, moving, frozen_s: float, ignore: tuple[float, ...]) -> np.ndarray:
    """Samples in stretches of one repeated value lasting ≥ frozen_s while moving."""
    same = v[1:] == v[:-1]  # NaN never equal
    if moving is not None:
        same &= moving[1:] & moving[:-1]
    for x in ignore:
        same &= v[1:] != x
    out = np.zeros(len(v), bool)
    if not same.any():
        return out
    edges = np.diff(np.concatenate([[0], same.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # pairs k..end: samples k..end
    long = (t[ends] - t[starts]) >= frozen_s
    for a, b in zip(starts[long], ends[long], strict=True):
        out[a:b + 1] = True
    return out


def _time_gaps(t: np.ndarray, limits: Limits) -> list[tuple[int, int]]:
    if limits.gap_factor is None or len(t) < 3:
        return []
    dt = np.diff(t)
    thr = max(limits.gap_factor * float(np.median(dt)), limits.gap_min_s)
    return [(int(k), int(k) + 1) for k in np.flatnonzero(dt > thr)]


def _finding(name, rule, flagged, v, limit, center=None) -> Finding:
    idx = np.flatnonzero(flagged)
    vals = v[idx]
    if rule == "non_finite" or center is None:
        k = int(np.argmax(np.where(np.isfinite(vals), np.abs(vals), np.inf)))
    else:
        k = int(np.argmax(np.abs(vals - center)))
    return Finding(name, rule, idx, float(vals[k]), limit, float(np.min(vals)), float(np.max(vals)))


def _stretches(idx: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs of sample indices as (first, last)."""
    if not len(idx):
        return []
    cut = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[cut + 1]]
    ends = np.r_[idx[cut], idx[-1]]
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _problem(m: MappedFile, f: Finding) -> Problem:
    st = _stretches(f.idx)
    where = ", ".join(f"{int(m.rows[a])}" if a == b else f"{int(m.rows[a])}-{int(m.rows[b])}"
                      for a, b in st[:MAX_STRETCHES_LISTED])
    more = f" and {len(st) - MAX_STRETCHES_LISTED} more" if len(st) > MAX_STRETCHES_LISTED else ""
    n, tot = len(f.idx), len(m.time_s)
    what = {"non_finite": "non-finite or sentinel value", "range": "value out of range",
            "rate": "implausible step", "frozen": "frozen at a constant"}[f.rule]
    share = f" ({100 * n / tot:.3g} % of the file)" if n / tot >= 0.001 else ""
    return Problem("warning", f"qc_{f.rule}", f"{what}: {n} sample(s){share} in {len(st)} stretch(es) "
                   f"({m.row_kind}s {where}{more}); {_values(f)}; rule: {f.limit}; flagged in "
                   f"{QC_PREFIX}{f.channel}, excluded from fits", file=m.file, channel=f.channel,
                   row=int(m.rows[f.idx[0]]), row_kind=m.row_kind)


def _finding_record(m: MappedFile, f: Finding) -> dict:
    st = _stretches(f.idx)
    return {"channel": f.channel, "rule": f.rule, "file": m.file, "n_samples": len(f.idx),
            "rows": [[int(m.rows[a]), int(m.rows[b])] for a, b in st[:MAX_STRETCHES_KEPT]],
            "n_stretches": len(st), "worst": f.worst if math.isfinite(f.worst) else str(f.worst),
            "limit": f.limit}


def _values(f: Finding) -> str:
    if f.lo == f.hi or not (math.isfinite(f.lo) or math.isfinite(f.hi)):
        return f"value {f.worst:.6g}"
    return f"values {f.lo:.6g} to {f.hi:.6g}, worst {f.worst:.6g}"


def _g(x) -> str:
    return "none" if x is None else f"{x:.6g}"


# ----------------------------------------------------------------------------------------
# the run's mask


def run_masks(mapped: list[MappedFile], time_s: np.ndarray, columns: dict) -> dict[str, np.ndarray]:
    """Per-channel masks on the run's time base: the first file's as they are; another file's
    channel is flagged at a merged sample when either source sample it is interpolated or held
    from is flagged. The first file giving a channel wins (as in the merge)."""
    out: dict[str, np.ndarray] = {}
    seen: set[str] = set()
    for k, m in enumerate(mapped):
        qc = m.meta.get("qc") or {}
        for name in m.columns:
            if name in seen:
                continue
            seen.add(name)
            mk = qc.get(name)
            if mk is None or name not in columns:
                continue
            if k == 0:
                out[name] = mk
                continue
            src = m.time_s
            j = np.clip(np.searchsorted(src, time_s, side="left"), 0, len(src) - 1)
            jm = np.clip(j - 1, 0, len(src) - 1)
            merged = mk[j] | mk[jm]
            merged[(time_s < src[0]) | (time_s > src[-1])] = 0
            if merged.any():
                out[name] = merged
    return out


def add_mask_columns(df, masks: dict[str, np.ndarray]):
    """``df`` with a ``qc__<channel>`` uint8 column after each flagged channel."""
    if not masks:
        return df
    cols = {}
    for name in df.columns:
        cols[name] = df[name]
        if name in masks:
            cols[QC_PREFIX + name] = np.asarray(masks[name], np.uint8)
    import pandas as pd
    return pd.DataFrame(cols, copy=False)  # no consolidation copy of every column


def summary(mapped: list[MappedFile], masks: dict[str, np.ndarray]) -> dict:
    """The run metadata's ``quality`` entry: flagged samples per channel and every finding."""
    return {"mask_columns": {n: QC_PREFIX + n for n in masks}, "bits": QC_BITS,
            "n_flagged": {n: int(np.count_nonzero(v)) for n, v in masks.items()},
            "findings": [f for m in mapped for f in m.meta.get("qc_findings", [])]}


def apply_mask(df, quality: str = "mask"):
    """``quality='mask'``: flagged samples NaN, mask columns dropped; ``'raw'``: values as logged,
    mask columns kept."""
    if quality not in ("mask", "raw"):
        raise ValueError(f"quality must be 'mask' or 'raw', got {quality!r}")
    qcols = [c for c in df.columns if c.startswith(QC_PREFIX)]
    if quality == "raw" or not qcols:
        return df
    for q in qcols:
        ch = q[len(QC_PREFIX):]
        if ch in df.columns:
            flagged = df[q].to_numpy() != 0
            if flagged.any():
                v = df[ch].to_numpy(dtype=np.float64, copy=True)
                v[flagged] = np.nan
                df[ch] = v
    return df.drop(columns=qcols)


def is_mask_column(name: str) -> bool:
    return name.startswith(QC_PREFIX)


__all__ = ["QC_BITS", "QC_PREFIX", "Limits", "add_mask_columns", "apply_mask", "build_limits", "check_file",
           "config_sha256", "run_masks", "summary", "vehicle_or_problem"]
