"""The time column of a text log as the logger wrote it -> seconds on the file's time base.

Numbers in a unit (s, ms, us, ns, ...), epochs in any of those (the absolute start kept
exactly as integer nanoseconds, time relative to it), date-time strings with or without a
time zone, and a clock that restarts at every lap (accumulated, the restarts recorded).
"""
from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ingest.problems import Problem, error
from ingest.units import UnitError, default_units

EPOCH_MIN_S = 1.0e9  # 2001-09-09: a relative clock never reads this many seconds
EXACT_DIGITS = {"s": 9, "sec": 9, "ms": 6, "us": 3, "µs": 3, "μs": 3, "ns": 0}
OFFSET_RE = re.compile(r"^(?:UTC|GMT)?\s*([+-])(\d{1,2}):?(\d{2})?$")
NUMBER_RE = r"[+-]?\d+(?:\.\d*)?"


@dataclass
class TimeColumn:
    """Time in seconds from the file's first sample (or the logger's own origin for relative
    clocks), what was done to get it, and problems."""

    seconds: np.ndarray
    meta: dict = field(default_factory=dict)
    note: str = ""
    problems: list[Problem] = field(default_factory=list)


def parse_timezone(tz: str):
    """A tz for pandas from 'UTC', an IANA name ('Europe/Berlin') or a fixed offset ('+02:00')."""
    m = OFFSET_RE.match(tz.strip())
    if m:
        sign = -1 if m.group(1) == "-" else 1
        minutes = int(m.group(2)) * 60 + int(m.group(3) or 0)
        if minutes > 18 * 60:
            raise ValueError(f"offset {tz!r} is more than 18 h")
        return _dt.timezone(sign * _dt.timedelta(minutes=minutes))
    from zoneinfo import ZoneInfo, ZoneInfoNotFoundError
    try:
        return ZoneInfo(tz.strip())
    except (ZoneInfoNotFoundError, ValueError, OSError):
        raise ValueError(f"unknown time zone {tz!r} (use UTC, an IANA name such as Europe/Berlin, or +02:00)") from None


def _to_seconds_scale(unit: str, file: str, channel: str) -> float:
    try:
        return default_units().conversion(unit, "s", "time").scale
    except UnitError as exc:
        raise error("unknown_unit", f"time channel: {exc}", file=file, channel=channel) from None


def exact_ns(strings: pd.Series, unit: str) -> tuple[np.ndarray, bool] | None:
    """Integer nanoseconds of decimal strings in ``unit`` (s/ms/us/ns), exactly (no float on the
    way), and whether digits below 1 ns were cut. None if a string is not a plain decimal."""
    digits = EXACT_DIGITS.get(unit)
    if digits is None:
        return None
    s = strings.str.strip()
    if not s.str.fullmatch(NUMBER_RE).all():
        return None
    neg = s.str.startswith("-").to_numpy()
    body = s.str.lstrip("+-")
    parts = body.str.partition(".")
    ip, fp = parts[0], parts[2]
    if (ip.str.len() > 19 - digits).any():
        return None
    cut = bool((fp.str.slice(digits).str.strip("0") != "").any())
    val = ip.astype(np.int64).to_numpy() * np.int64(10 ** digits)
    if digits:
        frac = fp.str.slice(0, digits).str.pad(digits, side="right", fillchar="0")
        val = val + frac.astype(np.int64).to_numpy()
    return np.where(neg, -val, val), cut


def _bad_cell(values: pd.Series, ok: np.ndarray, lines, what: str, file: str, channel: str):
    i = int(np.flatnonzero(~ok)[0])
    return error("bad_time", f"time value {values.iloc[i]!r} is not {what} ({int((~ok).sum())} such value(s)); "
                 "check time.format / time.unit in the logger profile", file=file, channel=channel,
                 row=int(lines[i]), row_kind="line")


def parse_numeric_time(values, lines, unit: str, epoch: str, decimal: str, file: str,
                       channel: str, numbers: np.ndarray | None = None) -> TimeColumn:
    """Numbers in ``unit``; an epoch (declared, or auto: >= 1e9 s) keeps ``start_time_ns`` exactly.
    ``values``: the cells as strings (a Series, or a function giving it, called only when the
    strings are needed); ``numbers``: the same cells already read as float64, every one finite
    (``arrow_body.time_numbers``), if the caller has them."""
    strings = values if callable(values) else (lambda: values)
    s = None
    if numbers is None:
        values = strings()
        s = values.str.strip()
        if decimal == ",":
            s = s.str.replace(",", ".", regex=False)
        v = pd.to_numeric(s, errors="coerce").to_numpy(dtype=np.float64)
        ok = np.isfinite(v)
        if not ok.all():
            raise _bad_cell(values, ok, lines, f"a number in {unit}", file, channel)
    else:
        v = numbers
    scale = _to_seconds_scale(unit, file, channel)
    is_epoch = epoch == "true" or (epoch == "auto" and len(v) and abs(v[0] * scale) >= EPOCH_MIN_S)
    if not is_epoch:
        return TimeColumn(seconds=v * scale, note=f"{unit} -> s" if scale != 1.0 else "")
    if s is None:
        s = strings().str.strip()
        if decimal == ",":
            s = s.str.replace(",", ".", regex=False)
    exact = exact_ns(s, unit)
    meta: dict = {"time_epoch_unit": unit}
    problems = []
    if exact is not None:
        ns, cut = exact
        if cut:
            problems.append(Problem("info", "time_resolution", f"epoch digits below 1 ns are cut ({unit})",
                                    file=file, channel=channel))
    else:  # exponent notation or a unit without an exact decimal scale: as exact as float64 allows
        ns = np.round(v * scale * 1e9).astype(np.int64)
        problems.append(Problem("warning", "time_inexact", f"epoch in {unit} written as {s.iloc[0]!r}: the start "
                                "time is kept only to float64 precision", file=file, channel=channel))
    meta["start_time_ns"] = int(ns[0])
    rel = (ns - ns[0]).astype(np.float64) / 1e9
    return TimeColumn(seconds=rel, meta=meta, problems=problems,
                      note=f"epoch in {unit}; start {_iso(int(ns[0]))} subtracted")


def parse_datetime_time(values: pd.Series, lines, fmt: str, timezone: str | None, file: str,
                        channel: str) -> TimeColumn:
    """Date-time strings (``fmt`` = 'iso8601' or a strptime format); naive strings are in
    ``timezone`` (default UTC, noted). ``start_time_ns`` is the first sample, UTC, exact."""
    s = values.str.strip()
    pd_fmt = "ISO8601" if fmt == "iso8601" else fmt
    problems: list[Problem] = []
    try:
        dt = pd.to_datetime(s, format=pd_fmt, errors="coerce", utc=False)
    except (ValueError, TypeError):  # mixed offsets: parse to UTC directly
        dt = pd.to_datetime(s, format=pd_fmt, errors="coerce", utc=True)
    if dt.dtype == object:  # mixed offsets came back as objects
        dt = pd.to_datetime(s, format=pd_fmt, errors="coerce", utc=True)
    ok = dt.notna().to_numpy()
    if not ok.all():
        raise _bad_cell(values, ok, lines, f"a date-time in format {fmt!r}", file, channel)
    meta: dict = {}
    if dt.dt.tz is None:
        if timezone is None:
            tzname = "UTC"
            problems.append(Problem("info", "timezone_assumed", "date-times carry no time zone and the profile "
                                    "sets none (time.timezone): UTC assumed for the start time", file=file,
                                    channel=channel))
        else:
            tzname = timezone
        try:
            dt = dt.dt.tz_localize(parse_timezone(tzname), ambiguous="raise", nonexistent="raise")
        except (ValueError, TypeError) as exc:  # pytz/pandas: ambiguous or non-existent local times
            raise error("bad_time", f"date-times in time zone {tzname}: {exc}", file=file, channel=channel) from None
        meta["timezone"] = tzname if timezone else "UTC (assumed)"
    else:
        meta["timezone"] = str(dt.dt.tz)
    ns = dt.dt.tz_convert("UTC").dt.tz_localize(None).astype("datetime64[ns]").to_numpy().astype(np.int64)
    if dt.iloc[0].year == 1900:  # a time of day without a date: no absolute start
        meta["time_of_day_only"] = True
        problems.append(Problem("info", "no_date", "time of day without a date: no absolute start time",
                                file=file, channel=channel))
    else:
        meta["start_time_ns"] = int(ns[0])
    rel = (ns - ns[0]).astype(np.float64) / 1e9
    return TimeColumn(seconds=rel, meta=meta, problems=problems,
                      note=f"date-time ({fmt}); start {_iso(int(ns[0]))} subtracted")


def accumulate_restarts(t: np.ndarray, lines, file: str, channel: str) -> tuple[np.ndarray, dict, list[Problem]]:
    """A clock that restarts (jumps back) at every lap made continuous: each restart continues
    from the previous sample plus one sample period (the median positive step). Returns the
    time, meta ``clock_restarts_s`` (accumulated time of each restart sample = a lap boundary)
    and ``clock_restart_rows`` (file lines), and an info problem."""
    d = np.diff(t)
    back = np.flatnonzero(d < 0) + 1
    if not len(back):
        return t, {"clock_restarts_s": []}, []
    pos = d[d > 0]
    period = float(np.median(pos)) if len(pos) else 0.0
    offsets = np.zeros(len(t))
    for i in back:
        offsets[i] = (t[i - 1] + period) - t[i]
    out = t + np.cumsum(offsets)
    restarts = [float(out[i]) for i in back]
    meta = {"clock_restarts_s": restarts, "clock_restart_rows": [int(lines[i]) for i in back],
            "clock_period_s": period}
    p = Problem("info", "clock_restarts", f"clock restarts {len(back)} time(s) (lap boundaries at "
                f"{', '.join(f'{x:.6g}' for x in restarts[:5])}{' …' if len(back) > 5 else ''} s); accumulated, "
                f"each restart continuing one sample period ({period:.6g} s) after the previous sample",
                file=file, channel=channel, row=int(lines[back[0]]), row_kind="line")
    return out, meta, [p]


def restart_hint(t: np.ndarray, lines, profile, file: str, channel: str) -> list[Problem]:
    """A warning when time jumps back, pointing at ``time.restarts: accumulate``."""
    back = np.flatnonzero(np.diff(t) < 0) + 1
    if not len(back):
        return []
    return [Problem("warning", "clock_restarts", f"time jumps back {len(back)} time(s) (first to {t[back[0]]:.6g} "
                    f"after {t[back[0] - 1]:.6g}): if the logger restarts its clock each lap, set "
                    f"time: {{restarts: accumulate}} in {profile.path}", file=file, channel=channel,
                    row=int(lines[back[0]]), row_kind="line")]


def _iso(ns: int) -> str:
    s, rem = divmod(ns, 10 ** 9)
    return _dt.datetime.fromtimestamp(s, _dt.UTC).strftime("%Y-%m-%dT%H:%M:%S") + f".{rem:09d}Z"
