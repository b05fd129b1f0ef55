"""Track builders: every way a :class:`~models.track_geometry.Track` is made -- from x/y
centrelines (:func:`from_xy`), GPS (:func:`from_gps`), distance/curvature tables
(:func:`from_curvature`), logged speed and yaw rate (:func:`from_speed_yaw`), design
elements (:func:`from_elements`) and the :func:`straight` / :func:`circle` helpers. Smoothing
and loop closure are described in :mod:`models.track_geometry`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from models.track_geodesy import lla_to_enu
from models.track_geometry import (
    MAX_PLAUSIBLE_LENGTH_M,
    MIN_LENGTH_M,
    MIN_PLAUSIBLE_RADIUS_M,
    MIN_POINTS,
    TWO_PI,
    Track,
    TrackError,
    _cell_average,
    _check_plausible_curvature,
    _close_loop,
    _grid,
    _savgol,
    _where,
    find_self_intersections,
)


def _finish(name: str, grid: np.ndarray, ds: float, kappa: np.ndarray, closed: bool, *,
            grade: np.ndarray | None = None, x: np.ndarray | None = None, y: np.ndarray | None = None,
            heading: np.ndarray | None = None, source: str = "", licence: str = "",
            smooth_window_m: float = 0.0, check: bool = True, close: bool = True,
            heading_tol_rad: float = 0.35, gap_tol_m: float | None = None,
            meta: Mapping[str, Any] | None = None) -> Track:
    """Common tail of the builders: smoothing, plausibility, loop closure, Track."""
    kappa = _savgol(kappa, ds, smooth_window_m, closed)
    if check:
        _check_plausible_curvature(kappa, ds, source or name)
    if closed and close:
        kappa = _close_loop(kappa, ds, source=source or name, heading_tol_rad=heading_tol_rad,
                            gap_tol_m=gap_tol_m)
    return Track(name=name, distance_m=grid, curvature_1pm=kappa, closed=closed, grade_rad=grade,
                 x_m=x, y_m=y, heading_rad=heading, source=source, licence=licence, meta=dict(meta or {}))


# --------------------------------------------------------------------------------------------------
# builders
# --------------------------------------------------------------------------------------------------
def from_xy(x_m: npt.ArrayLike, y_m: npt.ArrayLike, *, closed: bool, ds_m: float = 0.5, name: str = "xy",
            z_m: npt.ArrayLike | None = None, position_noise_m: float = 0.0, smooth_window_m: float = 0.0,
            source: str = "", licence: str = "", check_intersections: bool = True,
            rows: npt.ArrayLike | None = None, row_label: str = "row",
            meta: Mapping[str, Any] | None = None) -> Track:
    """Track from centreline points [m] (x east, y north), smoothed and resampled every ``ds_m``.

    Cubic (periodic if ``closed``) smoothing spline with ``S = N·σ²``, ``σ = position_noise_m``
    (0 = interpolating; for noisy data a σ somewhat above the true noise gives smoother κ);
    arc length from the spline (dense sampling), curvature from its derivatives; optional ``z_m``
    gives the grade ``θ = atan(dz/ds)``. For a closed lap the last point may repeat the first; else
    the closing gap must be ≲ 5 typical spacings. ``rows`` maps point index → file row/line for the
    error messages.
    """
    x = np.asarray(x_m, float).ravel()
    y = np.asarray(y_m, float).ravel()
    where = _where(source)
    if x.shape != y.shape:
        raise TrackError(f"{where}x and y have different lengths ({len(x)} vs {len(y)})")
    if rows is None:
        rows = np.arange(len(x))
    rows = np.asarray(rows)
    z = None if z_m is None else np.asarray(z_m, float).ravel()
    for nm, arr in (("x_m", x), ("y_m", y)) + ((("z_m", z),) if z is not None else ()):
        bad = np.flatnonzero(~np.isfinite(arr))
        if len(bad):
            raise TrackError(f"{where}column {nm} has NaN/inf at {row_label} {rows[bad[0]]}"
                             f"{f' (and {len(bad) - 1} more)' if len(bad) > 1 else ''}")
    if len(x) < MIN_POINTS:
        raise TrackError(f"{where}too few points: {len(x)} (need at least {MIN_POINTS})")
    # drop repeated points (zero-length segments)
    step = np.hypot(np.diff(x), np.diff(y))
    scale = max(np.ptp(x), np.ptp(y), 1e-300)
    keep = np.concatenate(([True], step > 1e-9 * scale))
    x, y, rows = x[keep], y[keep], rows[keep]
    z = z[keep] if z is not None else None
    if closed and len(x) > 2:
        step = np.hypot(np.diff(x), np.diff(y))
        gap = float(np.hypot(x[-1] - x[0], y[-1] - y[0]))
        med = float(np.median(step))
        if gap <= 1e-6 * scale or gap < 0.05 * med:  # last point repeats the first
            x, y, rows = x[:-1], y[:-1], rows[:-1]
            z = z[:-1] if z is not None else None
        elif gap > max(5.0 * med, 1e-3):
            raise TrackError(
                f"{where}closed lap whose ends don't meet: the last point ({row_label} {rows[-1]}) is "
                f"{gap:.3g} m from the first ({row_label} {rows[0]}), {gap / med:.1f}× the median point "
                "spacing (allowed 5×); is it an open track (closed: false)?")
    if len(x) < MIN_POINTS:
        raise TrackError(f"{where}too few distinct points: {len(x)} (need at least {MIN_POINTS})")
    if check_intersections:
        hits = find_self_intersections(x, y, closed)
        if len(hits):
            i, j = hits[0]
            nn = len(x)
            raise TrackError(
                f"{where}centreline intersects itself: segment {row_label}s {rows[i]}–{rows[(i + 1) % nn]} "
                f"crosses {row_label}s {rows[j]}–{rows[(j + 1) % nn]} ({len(hits)} crossing segment pair(s));"
                " a figure-eight must be given as distance/curvature or built from elements")
    # chord-length parameter
    if closed:
        xp, yp = np.append(x, x[0]), np.append(y, y[0])
        zp = np.append(z, z[0]) if z is not None else None
    else:
        xp, yp, zp = x, y, z
    chord = np.hypot(np.diff(xp), np.diff(yp))
    u = np.concatenate(([0.0], np.cumsum(chord)))
    length_chord = u[-1]
    if not (MIN_LENGTH_M <= length_chord <= MAX_PLAUSIBLE_LENGTH_M):
        raise TrackError(
            f"{where}centreline length {length_chord:.4g} m is implausible (expected "
            f"{MIN_LENGTH_M:g} m … {MAX_PLAUSIBLE_LENGTH_M:g} m): are x_m/y_m in metres?")
    npts = len(xp)
    kdeg = 3 if npts > 4 else 2
    smooth = npts * position_noise_m ** 2
    from scipy.interpolate import splev, splprep  # 0.4 s to import: only when a centreline is fitted

    try:
        tck, _ = splprep([xp, yp], u=u, s=smooth, k=kdeg, per=1 if closed else 0, quiet=1)
    except Exception as exc:  # FITPACK input errors
        raise TrackError(f"{where}cannot fit a spline through the centreline: {exc}") from exc
    # arc length of the spline by dense sampling of |r'(u)|
    m = max(16 * npts, int(8 * length_chord / ds_m), 2000)
    ud = np.linspace(u[0], u[-1], m)
    dx, dy = splev(ud, tck, der=1)
    speed = np.hypot(dx, dy)
    sd = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(ud))))
    length = float(sd[-1])
    grid, ds = _grid(length, ds_m, closed)
    ug = np.interp(grid, sd, ud)
    xg, yg = splev(ug, tck)
    d1x, d1y = splev(ug, tck, der=1)
    d2x, d2y = splev(ug, tck, der=2)
    kappa = (d1x * d2y - d1y * d2x) / np.hypot(d1x, d1y) ** 3
    heading = np.unwrap(np.arctan2(d1y, d1x))
    grade = None
    if zp is not None:
        sp = np.interp(u, ud, sd)  # arc length at the input points
        zs = np.interp(grid, sp, zp)
        zs = _savgol(zs, ds, max(smooth_window_m, 10.0), closed)  # ≥ 10 m: grade is noisy
        dz = (np.roll(zs, -1) - np.roll(zs, 1)) / (2 * ds) if closed else np.gradient(zs, ds)
        grade = np.arctan(dz)
    i = int(np.argmax(np.abs(kappa)))
    if np.abs(kappa[i]) > 1.0 / MIN_PLAUSIBLE_RADIUS_M and not smooth_window_m:
        near = int(np.argmin(np.abs(np.interp(u, ud, sd) - grid[i])))
        raise TrackError(
            f"{where}centreline curvature reaches |κ| = {abs(kappa[i]):.4g} 1/m (radius "
            f"{1 / abs(kappa[i]):.3g} m) near {row_label} {rows[min(near, len(rows) - 1)]}: a driven line needs "
            f"radius ≥ {MIN_PLAUSIBLE_RADIUS_M:g} m; are x_m/y_m in metres, or is the data noisy "
            "(set position_noise_m)?")
    return _finish(name, grid, ds, kappa, closed, grade=grade, x=xg, y=yg,
                   heading=heading, source=source, licence=licence,
                   smooth_window_m=smooth_window_m, meta=meta)


def from_gps(lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike, *, closed: bool, alt_m: npt.ArrayLike | None = None,
             ds_m: float = 0.5, name: str = "gps", position_noise_m: float = 0.3, smooth_window_m: float = 10.0,
             min_spacing_m: float = 0.5, source: str = "", licence: str = "",
             meta: Mapping[str, Any] | None = None) -> Track:
    """Track from GPS latitude/longitude [deg] (and altitude [m] → grade) via a local ENU projection.

    The points are thinned to ≥ ``min_spacing_m`` of path between kept points (removes stationary
    jitter), then passed to :func:`from_xy`: smoothing spline with ``position_noise_m`` [m] (set it at
    or a little above the receiver's noise σ) and Savitzky–Golay on κ over ``smooth_window_m`` [m].
    κ is a second derivative of position: with σ = 0.3 m GPS every 1 m the defaults leave ~20 % noise
    on κ of a 40 m circle and blunt a 7 m hairpin's peak; RTK-grade GPS (σ ≈ 0.02 m) needs far less.
    """
    lat = np.asarray(lat_deg, float).ravel()
    lon = np.asarray(lon_deg, float).ravel()
    where = _where(source)
    for nm, arr, lim in (("lat_deg", lat, 90.0), ("lon_deg", lon, 180.0)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if len(bad):
            raise TrackError(f"{where}column {nm} has NaN/inf at row {bad[0]}")
        if np.any(np.abs(arr) > lim):
            raise TrackError(f"{where}column {nm} outside ±{lim:g}°: is it in degrees?")
    if len(lat) < MIN_POINTS:
        raise TrackError(f"{where}too few GPS points: {len(lat)} (need at least {MIN_POINTS})")
    e, nn, u = lla_to_enu(lat, lon, alt_m)
    path = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(e), np.diff(nn)))))
    _, idx = np.unique(np.floor(path / max(min_spacing_m, 1e-6)), return_index=True)
    return from_xy(e[idx], nn[idx], closed=closed, ds_m=ds_m, name=name,
                   z_m=None if alt_m is None else u[idx], position_noise_m=position_noise_m,
                   smooth_window_m=smooth_window_m, source=source, licence=licence, rows=idx,
                   meta=meta)


def from_curvature(distance_m: npt.ArrayLike, curvature_1pm: npt.ArrayLike, *, closed: bool, ds_m: float = 0.5,
                   name: str = "curvature", grade_rad: npt.ArrayLike | None = None, smooth_window_m: float = 0.0,
                   source: str = "", licence: str = "", rows: npt.ArrayLike | None = None, row_label: str = "row",
                   column: str = "curvature_1pm", heading_tol_rad: float = 0.35, gap_tol_m: float | None = None,
                   meta: Mapping[str, Any] | None = None) -> Track:
    """Track from a distance [m] / curvature [1/m] table, cell-averaged onto the grid.

    ``distance_m`` must increase strictly; for a closed lap the last row is the finish line
    (``s = L``, same place as the first row), so the lap length is ``d[-1] − d[0]``. The closed lap
    must turn ±2π (±``heading_tol_rad``) and end within ``gap_tol_m`` of its start, then it is closed
    exactly. Curvature must be plausible for a car (|κ| ≤ 1/3 m⁻¹; not all |κ| < 1e-4 unless zero).
    """
    d = np.asarray(distance_m, float).ravel()
    k = np.asarray(curvature_1pm, float).ravel()
    where = _where(source)
    rows = np.arange(len(d)) if rows is None else np.asarray(rows)
    cols: tuple[tuple[str, np.ndarray], ...] = (("distance_m", d), (column, k))
    if grade_rad is not None:
        cols += (("grade_rad", np.asarray(grade_rad, float).ravel()),)
    for nm, arr in cols:
        if len(arr) != len(d):
            raise TrackError(f"{where}column {nm} has {len(arr)} values, distance_m has {len(d)}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if len(bad):
            raise TrackError(f"{where}column {nm} has NaN/inf at {row_label} {rows[bad[0]]}"
                             f"{f' (and {len(bad) - 1} more)' if len(bad) > 1 else ''}")
    if len(d) < MIN_POINTS:
        raise TrackError(f"{where}too few points: {len(d)} (need at least {MIN_POINTS})")
    step = np.diff(d)
    bad = np.flatnonzero(step <= 0)
    if len(bad):
        i = bad[0] + 1
        raise TrackError(f"{where}column distance_m is not strictly increasing at {row_label} "
                         f"{rows[i]}: {d[i]:g} after {d[i - 1]:g}")
    kmax = float(np.max(np.abs(k)))
    if kmax > 1.0 / MIN_PLAUSIBLE_RADIUS_M:
        i = int(np.argmax(np.abs(k)))
        hint = " (it looks like 1/km: divide by 1000 or name the column curvature_1pkm)" \
            if kmax > 10.0 else ""
        raise TrackError(
            f"{where}column {column} has |κ| = {kmax:.4g} at {row_label} {rows[i]} (radius "
            f"{1 / kmax:.3g} m): expected curvature in 1/m with |κ| ≤ {1 / MIN_PLAUSIBLE_RADIUS_M:.3f} "
            f"(radius ≥ {MIN_PLAUSIBLE_RADIUS_M:g} m){hint}")
    if 0.0 < kmax < 1e-4:
        raise TrackError(
            f"{where}column {column} has |κ| ≤ {kmax:.3g} 1/m everywhere (every radius > 10 km): "
            "implausibly small for a car track — is it in 1/mm or 1/km·1e-3? expected 1/m "
            "(a 10 m radius turn is 0.1 1/m); use exact zeros for a straight")
    length = float(d[-1] - d[0])
    if not (MIN_LENGTH_M <= length <= MAX_PLAUSIBLE_LENGTH_M):
        raise TrackError(f"{where}column distance_m spans {length:.4g} m, implausible for a track "
                         f"({MIN_LENGTH_M:g} m … {MAX_PLAUSIBLE_LENGTH_M:g} m): is it in metres?")
    d0 = d - d[0]
    grid, ds = _grid(length, ds_m, closed)
    kappa = _cell_average(d0, k, grid, ds, closed, length)
    grade = None
    if grade_rad is not None:
        grade = _cell_average(d0, np.asarray(grade_rad, float), grid, ds, closed, length)
    return _finish(name, grid, ds, kappa, closed, grade=grade, source=source, licence=licence,
                   smooth_window_m=smooth_window_m, heading_tol_rad=heading_tol_rad,
                   gap_tol_m=gap_tol_m, meta=meta)


def from_speed_yaw(time_s: npt.ArrayLike, speed_mps: npt.ArrayLike, yaw_rate_radps: npt.ArrayLike, *,
                   closed: bool = False, ds_m: float = 0.5, name: str = "logged", min_speed_mps: float = 3.0,
                   smooth_window_m: float = 3.0, source: str = "", licence: str = "",
                   heading_tol_rad: float = 0.6, gap_tol_m: float | None = None, estimate_gyro_bias: bool = True,
                   meta: Mapping[str, Any] | None = None) -> Track:
    """Track from a car's log: distance ``s = ∫v dt`` (trapezoid), curvature ``κ = ω/v``.

    Yaw rate ω [rad/s] positive = turning left (ISO 8855, z up; negate SAE J670 z-down logs).
    Samples with ``v < min_speed_mps`` are masked (κ = ω/v is noise there) and bridged by
    interpolation in distance; κ is cell-averaged onto the grid and Savitzky–Golay smoothed over
    ``smooth_window_m``. ``closed=True`` means the log covers exactly one lap, line to line; then a
    constant gyro bias is estimated from the lap's heading error (``meta['gyro_bias_radps']``; the
    turn may miss ±2π by up to ``heading_tol_rad`` before that) and removed, and the lap is closed.
    """
    t = np.asarray(time_s, float).ravel()
    v = np.asarray(speed_mps, float).ravel()
    w = np.asarray(yaw_rate_radps, float).ravel()
    where = _where(source)
    for nm, arr in (("time_s", t), ("speed_mps", v), ("yaw_rate_radps", w)):
        if len(arr) != len(t):
            raise TrackError(f"{where}{nm} has {len(arr)} samples, time_s has {len(t)}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if len(bad):
            raise TrackError(f"{where}channel {nm} has NaN/inf at sample {bad[0]}")
    if len(t) < MIN_POINTS:
        raise TrackError(f"{where}too few samples: {len(t)} (need at least {MIN_POINTS})")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        raise TrackError(f"{where}channel time_s is not strictly increasing at sample {bad[0] + 1}")
    if np.any(v < -0.5):
        raise TrackError(f"{where}channel speed_mps is negative (min {v.min():.3g} m/s) at sample "
                         f"{int(np.argmin(v))}: reversing is not a track")
    v = np.maximum(v, 0.0)
    dist = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    ok = v >= min_speed_mps
    if ok.sum() < MIN_POINTS:
        raise TrackError(f"{where}fewer than {MIN_POINTS} samples at ≥ {min_speed_mps:g} m/s: "
                         "nothing to build a track from")
    kraw = w[ok] / v[ok]
    dk = dist[ok]
    strictly = np.concatenate(([True], np.diff(dk) > 0))
    dk, kraw = dk[strictly], kraw[strictly]
    length = float(dist[-1])
    k_first, k_last = kraw[0], kraw[-1]
    # pad to [0, L]; a closed lap wraps (the start continues the end), an open one holds its ends
    if dk[0] > 0:
        dk = np.concatenate(([0.0], dk))
        kraw = np.concatenate(([k_last if closed else k_first], kraw))
    if dk[-1] < length:
        dk = np.concatenate((dk, [length]))
        kraw = np.concatenate((kraw, [k_first if closed else k_last]))
    if not (MIN_LENGTH_M <= length <= MAX_PLAUSIBLE_LENGTH_M):
        raise TrackError(f"{where}logged distance {length:.4g} m is implausible for a track: "
                         "is speed_mps in m/s and time_s in s?")
    grid, ds = _grid(length, ds_m, closed)
    kappa = _cell_average(dk, kraw, grid, ds, closed, length)
    m = dict(meta or {})
    m.update({"min_speed_mps": min_speed_mps, "masked_fraction": float(1.0 - ok.mean())})
    if closed and estimate_gyro_bias:
        # a constant gyro offset b adds b/v to κ: the lap's heading turn is off by b·T_lap. Estimate
        # b = (ds·Σκ − 2πk) / ∫(1/v) ds over the unmasked lap and remove b/v before closing.
        inv_v = _cell_average(dk, np.interp(dk, dist[ok][strictly], 1.0 / v[ok][strictly]), grid, ds,
                              closed, length)
        turn = ds * kappa.sum()
        k_turns = np.round(turn / TWO_PI)
        if abs(k_turns) == 1:
            bias = (turn - TWO_PI * k_turns) / (ds * inv_v.sum())
            kappa = kappa - bias * inv_v
            m["gyro_bias_radps"] = float(bias)
    return _finish(name, grid, ds, kappa, closed, source=source, licence=licence,
                   smooth_window_m=smooth_window_m, heading_tol_rad=heading_tol_rad,
                   gap_tol_m=gap_tol_m, meta=m)


# --------------------------------------------------------------------------------------------------
# designed tracks: elements, straight, circle
# --------------------------------------------------------------------------------------------------
def _element_pieces(elements: Sequence[Any], source: str = "") -> list[tuple[float, float]]:
    """Expand design elements into (length_m, curvature_1pm) pieces.

    Elements (YAML/dict form):
      ``{straight: L}`` — length L [m];
      ``{arc: {radius_m: R, angle_deg: θ, direction: left|right}}`` — constant-radius turn;
      ``{slalom: {cones: N, spacing_m: p, offset_m: h, first: left|right}}`` — weave past N cones in a
      line ``p`` apart, passing each at lateral offset ``h``: arcs of radius ``R = p/(2 sin α)`` with
      ``tan(α/2) = 2h/p``: a half arc (α), N−2 full arcs (2α) alternating, a half arc (α) back to the
      entry heading; the path is ``(N−1)·p`` long along the cone line and ends offset ``2h`` sideways
      when N is even.
    """
    where = _where(source)
    pieces: list[tuple[float, float]] = []
    for idx, el in enumerate(elements):
        if not isinstance(el, dict) or len(el) != 1:
            raise TrackError(f"{where}element {idx}: expected one of straight/arc/slalom, got {el!r}")
        (kind, spec), = el.items()
        try:
            if kind == "straight":
                length = float(spec["length_m"] if isinstance(spec, dict) else spec)
                if length <= 0:
                    raise ValueError("length must be > 0")
                pieces.append((length, 0.0))
            elif kind == "arc":
                r = float(spec["radius_m"])
                ang = np.radians(float(spec["angle_deg"]))
                sign = {"left": 1.0, "right": -1.0}[spec.get("direction", "left")]
                if r <= 0 or ang <= 0:
                    raise ValueError("radius_m and angle_deg must be > 0")
                pieces.append((r * ang, sign / r))
            elif kind == "slalom":
                ncone = int(spec["cones"])
                p = float(spec["spacing_m"])
                h = float(spec["offset_m"])
                sign = {"left": 1.0, "right": -1.0}[spec.get("first", "left")]
                if ncone < 2 or p <= 0 or h <= 0:
                    raise ValueError("need cones ≥ 2, spacing_m > 0, offset_m > 0")
                alpha = 2.0 * np.arctan(2.0 * h / p)
                r = p / (2.0 * np.sin(alpha))
                pieces.append((r * alpha, sign / r))  # entry half arc, passing cone 1 at the start
                last = sign
                for _ in range(ncone - 2):  # one full arc per inner cone, alternating
                    last = -last
                    pieces.append((2.0 * r * alpha, last / r))
                pieces.append((r * alpha, -last / r))  # exit half arc, back to the entry heading
            else:
                raise KeyError(kind)
        except (KeyError, TypeError, ValueError) as exc:
            raise TrackError(f"{where}element {idx} ({kind}): bad or missing field {exc}") from exc
    return pieces


def from_elements(elements: Sequence[Any], *, closed: bool, ds_m: float = 0.5, name: str = "elements",
                  smooth_window_m: float = 0.0, source: str = "", licence: str = "",
                  meta: Mapping[str, Any] | None = None, gap_tol_m: float | None = None) -> Track:
    """Track from design elements (straights, arcs, slaloms; see :func:`_element_pieces`).

    The piecewise-constant κ is cell-averaged onto the grid (so ∫κ ds is exact); a closed design is
    then closed exactly (it must already close to within ``gap_tol_m``).
    """
    pieces = _element_pieces(elements, source or name)
    if not pieces:
        raise TrackError(f"{_where(source or name)}no elements")
    lengths = np.array([p[0] for p in pieces])
    kap = np.array([p[1] for p in pieces])
    ends = np.cumsum(lengths)
    length = float(ends[-1])
    # piecewise-constant κ as a piecewise-linear integral: Ψ(s) at the piece boundaries
    knots = np.concatenate(([0.0], ends))
    psi_k = np.concatenate(([0.0], np.cumsum(lengths * kap)))
    grid, ds = _grid(length, ds_m, closed)
    lo, hi = grid - 0.5 * ds, grid + 0.5 * ds
    if closed:
        def big(s: np.ndarray) -> np.ndarray:
            q = np.floor(s / length)
            turned: np.ndarray = np.interp(s - q * length, knots, psi_k) + q * psi_k[-1]
            return turned
        kappa = (big(hi) - big(lo)) / ds
    else:
        lo, hi = np.clip(lo, 0, length), np.clip(hi, 0, length)
        kappa = (np.interp(hi, knots, psi_k) - np.interp(lo, knots, psi_k)) / (hi - lo)
    m = dict(meta or {})
    m["elements"] = list(elements)
    return _finish(name, grid, ds, kappa, closed, source=source, licence=licence,
                   smooth_window_m=smooth_window_m, meta=m, gap_tol_m=gap_tol_m)


def straight(length_m: float = 75.0, ds_m: float = 0.5, name: str = "straight") -> Track:
    """Open straight of ``length_m`` [m] (default: the 75 m FSAE acceleration strip), κ = 0."""
    if not np.isfinite(length_m) or length_m < MIN_LENGTH_M:
        raise TrackError(f"straight length_m must be ≥ {MIN_LENGTH_M:g} m, got {length_m!r}")
    grid, _ = _grid(float(length_m), ds_m, False)
    return Track(name=name, distance_m=grid, curvature_1pm=np.zeros_like(grid), closed=False,
                 source="lapcal straight() helper", licence="CC0-1.0")


def circle(radius_m: float, ds_m: float = 0.5, direction: str = "left", name: str = "circle") -> Track:
    """Closed circle of ``radius_m`` [m]: κ = ±1/R, length 2πR, exact x/y starting at (0, 0) heading 0."""
    if not np.isfinite(radius_m) or radius_m < MIN_PLAUSIBLE_RADIUS_M:
        raise TrackError(f"circle radius_m must be ≥ {MIN_PLAUSIBLE_RADIUS_M:g} m, got {radius_m!r}")
    sign = {"left": 1.0, "right": -1.0}[direction]
    grid, _ = _grid(TWO_PI * radius_m, ds_m, True)
    phi = grid / radius_m
    return Track(name=name, distance_m=grid, curvature_1pm=np.full_like(grid, sign / radius_m),
                 closed=True, x_m=radius_m * np.sin(phi), y_m=sign * radius_m * (1.0 - np.cos(phi)),
                 heading_rad=sign * phi, source="lapcal circle() helper", licence="CC0-1.0")
