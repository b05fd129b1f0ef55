"""Track model: a driven line on a uniform distance grid.

A :class:`Track` holds the signed curvature ``κ(s)`` [1/m] (positive = left turn, i.e. the heading
``ψ`` grows counter-clockwise, ISO 8855 z-up) of the driven line on a uniform grid ``s_i = i·ds``
starting at 0, plus the reconstructed plane coordinates ``x(s)``, ``y(s)`` and heading ``ψ(s)``, and
an optional road grade ``θ(s)`` [rad] (positive = uphill).

Grid conventions
----------------
- open track (sprint, hill-climb, the 75 m accel strip): ``n`` points, ``s_{n-1} = L``, so
  ``L = (n-1)·ds``;
- closed lap: ``n`` points, the start is *not* repeated; the last segment joins ``s_{n-1}`` to
  ``s_0``, so ``L = n·ds`` and every array is periodic with period ``n``.

The requested ``ds_m`` is adjusted so that an integer number of steps fits the length exactly
(``ds = L / round(L/ds_req)``); :attr:`Track.ds_m` is the value actually used.

Discrete geometry (used everywhere, so that closure is exact in the discrete sense)
-----------------------------------------------------------------------------------
- heading:  ``ψ_{i+1} = ψ_i + Δψ_i``, ``Δψ_i = ds·(κ_i + κ_{i+1})/2`` (trapezoid; periodic for
  closed laps, where the total turn is ``ds·Σκ_i``);
- position: each step is the chord of a circular arc with the mean curvature,
  ``|Δr_i| = ds·sinc(Δψ_i/2)``, along the mid heading ``ψ_i + Δψ_i/2`` — exact for arcs and lines.

Builders (all return a :class:`Track`): :func:`from_xy`, :func:`from_gps`, :func:`from_curvature`,
:func:`from_speed_yaw`, :func:`from_elements`, :func:`straight`, :func:`circle`. Reading files and
bundled tracks (``data/tracks/``) is in :mod:`models.track_io` (:func:`load_track`, re-exported here).

Smoothing
---------
- x/y centrelines and GPS: a cubic smoothing spline through the points (``scipy.interpolate.splprep``,
  periodic for closed laps) with smoothing factor ``S = N·σ²`` where ``σ = position_noise_m`` is the
  expected position noise (0 → interpolating spline); curvature comes from the spline's analytic
  derivatives ``κ = (x'y'' − y'x'')/(x'² + y'²)^{3/2}``;
- optionally (``smooth_window_m > 0``, every builder) a Savitzky–Golay filter on ``κ(s)``, polynomial
  order 2, window ``smooth_window_m`` metres (``mode='wrap'`` for closed laps);
- closed laps are closed consistently: the smallest weighted correction ``δκ`` (weights ``|κ|`` plus a
  floor, so straights stay nearly straight) that makes the heading turn exactly ``±2π`` and the
  integrated end point meet the start, found by Gauss–Newton on the 3 closure equations.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import splev, splprep
from scipy.signal import savgol_filter

__all__ = [
    "Track",
    "TrackError",
    "MIN_PLAUSIBLE_RADIUS_M",
    "MAX_PLAUSIBLE_LENGTH_M",
    "integrate_curvature",
    "find_self_intersections",
    "lla_to_enu",
    "enu_to_lla",
    "from_xy",
    "from_gps",
    "from_curvature",
    "from_speed_yaw",
    "from_elements",
    "straight",
    "circle",
    "load_track",
    "track_from_config",
    "available_tracks",
]

#: Tightest driven-line radius a car can plausibly follow [m]; |κ| above 1/3 m⁻¹ means bad units/data.
MIN_PLAUSIBLE_RADIUS_M = 3.0
#: Longest plausible track [m] (the Nordschleife is ~20.8 km); longer means x/y not in metres.
MAX_PLAUSIBLE_LENGTH_M = 50_000.0
#: Shortest track accepted [m].
MIN_LENGTH_M = 5.0
#: Fewest input points any builder accepts.
MIN_POINTS = 4

TWO_PI = 2.0 * np.pi


class TrackError(ValueError):
    """Bad track input; the message names the file, column and row/line where relevant."""


def _where(source: str) -> str:
    return f"{source}: " if source else ""


# --------------------------------------------------------------------------------------------------
# discrete geometry
# --------------------------------------------------------------------------------------------------
def integrate_curvature(curvature_1pm, ds_m: float, closed: bool, x0_m: float = 0.0,
                        y0_m: float = 0.0, heading0_rad: float = 0.0):
    """Integrate κ on a uniform grid into heading and position (module docstring conventions).

    Returns ``(heading_rad, x_m, y_m)``; for a closed lap each has ``n+1`` entries, the last being the
    point reached after the closing segment (equal to the first for a perfectly closed lap); for an
    open track ``n`` entries.
    """
    k = np.asarray(curvature_1pm, dtype=float)
    if closed:
        dpsi = 0.5 * ds_m * (k + np.roll(k, -1))
    else:
        dpsi = 0.5 * ds_m * (k[:-1] + k[1:])
    psi = heading0_rad + np.concatenate(([0.0], np.cumsum(dpsi)))
    mid = psi[:-1] + 0.5 * dpsi
    chord = ds_m * np.sinc(dpsi / TWO_PI)  # np.sinc(x) = sin(πx)/(πx) → sin(Δψ/2)/(Δψ/2)
    x = x0_m + np.concatenate(([0.0], np.cumsum(chord * np.cos(mid))))
    y = y0_m + np.concatenate(([0.0], np.cumsum(chord * np.sin(mid))))
    return psi, x, y


def _grid(length_m: float, ds_m: float, closed: bool) -> tuple[np.ndarray, float]:
    """Uniform grid of spacing ≈ ds_m that fits ``length_m`` exactly (see module docstring)."""
    if not np.isfinite(ds_m) or ds_m <= 0:
        raise TrackError(f"ds_m must be a positive number of metres, got {ds_m!r}")
    if closed:
        n = max(int(round(length_m / ds_m)), 8)
        ds = length_m / n
        return ds * np.arange(n), ds
    n = max(int(round(length_m / ds_m)), 1) + 1
    ds = length_m / (n - 1)
    return ds * np.arange(n), ds


def _cell_average(d_m, values, grid_m, ds_m, closed, length_m):
    """Average of a piecewise-linear signal v(d) over the cells [s_i − ds/2, s_i + ds/2].

    Conserves ∫v ds (the heading turn when v = κ) for any input spacing, dense or sparse.
    """
    d = np.asarray(d_m, float)
    v = np.asarray(values, float)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(d))))
    if closed:
        total = cum[-1]

        def big_v(s):  # periodic continuation of the integral
            q = np.floor((s - d[0]) / length_m)
            return np.interp(s - q * length_m, d, cum) + q * total

        return (big_v(grid_m + 0.5 * ds_m) - big_v(grid_m - 0.5 * ds_m)) / ds_m
    lo = np.clip(grid_m - 0.5 * ds_m, d[0], d[-1])
    hi = np.clip(grid_m + 0.5 * ds_m, d[0], d[-1])
    return (np.interp(hi, d, cum) - np.interp(lo, d, cum)) / (hi - lo)


def _savgol(values, ds_m, window_m, closed):
    """Savitzky–Golay smoothing (order 2) with a window of ``window_m`` metres; no-op if 0."""
    if not window_m or window_m <= 0:
        return np.asarray(values, float)
    w = int(round(window_m / ds_m)) | 1  # odd
    n = len(values)
    if w < 5:
        return np.asarray(values, float)
    if w > n:
        w = n if n % 2 else n - 1
    return savgol_filter(values, w, 2, mode="wrap" if closed else "interp")


def _closure_residual(k, ds, turns):
    psi, x, y = integrate_curvature(k, ds, True)
    return np.array([TWO_PI * turns - (psi[-1] - psi[0]), x[0] - x[-1], y[0] - y[-1]]), x, y


def _close_loop(curvature_1pm, ds_m, *, source="", heading_tol_rad=0.35, gap_tol_m=None,
                iterations=8):
    """Smallest weighted δκ making a closed lap turn exactly ±2π and end at its start.

    Linearised closure equations for a change δκ(u): total turn ``∫δκ du``, end-point shift
    ``δx_L = −∫δκ(u)(y_L − y(u)) du`` and ``δy_L = ∫δκ(u)(x_L − x(u)) du``; the minimum-norm solution
    with weights ``W = |κ| + 0.05·mean|κ|`` is ``δκ = W Aᵀ (A W Aᵀ)⁻¹ r``, iterated (Gauss–Newton).
    Raises :class:`TrackError` if the uncorrected lap misses ±2π by more than ``heading_tol_rad`` or its
    end misses the start by more than ``gap_tol_m`` (default max(5 m, 3 % of the length)).
    """
    k = np.array(curvature_1pm, dtype=float)
    n = len(k)
    length = n * ds_m
    total = ds_m * k.sum()
    turns = int(np.round(total / TWO_PI))
    if gap_tol_m is None:
        gap_tol_m = max(5.0, 0.03 * length)
    r, x, y = _closure_residual(k, ds_m, turns)
    gap = float(np.hypot(r[1], r[2]))
    if abs(turns) != 1 or abs(r[0]) > heading_tol_rad:
        ratio = total / TWO_PI
        hint = ""
        if abs(ratio) > 100:
            hint = " — the curvature looks about 1000× too large: is it in 1/km instead of 1/m?"
        elif 0 < abs(ratio) < 0.01:
            hint = " — the curvature looks about 1000× too small: is it in 1/mm instead of 1/m?"
        raise TrackError(
            f"{_where(source)}closed lap does not close: its heading turns {total:.4g} rad "
            f"({np.degrees(total):.1f}°), expected ±2π (±360°) within {heading_tol_rad:.2f} rad{hint}")
    if gap > gap_tol_m:
        raise TrackError(
            f"{_where(source)}closed lap whose ends don't meet: after integrating the curvature the end "
            f"is {gap:.2f} m from the start (tolerance {gap_tol_m:.2f} m for a {length:.1f} m lap); "
            "is it really a closed lap (closed: false for an open track)?")
    w = np.abs(k) + 0.05 * max(np.mean(np.abs(k)), 1e-9)
    for _ in range(iterations):
        if abs(r[0]) < 1e-12 and np.hypot(r[1], r[2]) < 1e-9 * max(length, 1.0):
            break
        a = np.vstack([np.full(n, ds_m), -(y[-1] - y[:-1]) * ds_m, (x[-1] - x[:-1]) * ds_m])
        m = (a * w) @ a.T
        k = k + w * (a.T @ np.linalg.solve(m, r))
        r, x, y = _closure_residual(k, ds_m, turns)
    return k


def _check_plausible_curvature(curvature_1pm, ds_m, source, what="curvature"):
    k = np.abs(np.asarray(curvature_1pm))
    i = int(np.argmax(k))
    if k[i] > 1.0 / MIN_PLAUSIBLE_RADIUS_M:
        raise TrackError(
            f"{_where(source)}{what} reaches |κ| = {k[i]:.4g} 1/m (radius {1.0 / k[i]:.3g} m) at "
            f"s = {i * ds_m:.1f} m: a car's driven line needs radius ≥ {MIN_PLAUSIBLE_RADIUS_M:g} m "
            f"(|κ| ≤ {1.0 / MIN_PLAUSIBLE_RADIUS_M:.3f} 1/m); check the units (1/km? x/y in km?) or "
            "smooth noisy data (position_noise_m / smooth_window_m)")


# --------------------------------------------------------------------------------------------------
# the Track object
# --------------------------------------------------------------------------------------------------
def _frozen_array(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Track:
    """Driven line on a uniform distance grid (conventions in the module docstring).

    ``distance_m`` [m] grid from 0; ``curvature_1pm`` [1/m] signed, + = left; ``closed`` lap or open
    track; ``grade_rad`` [rad] road grade, + = uphill (zeros if not given); ``x_m``, ``y_m`` [m] and
    ``heading_rad`` [rad] are reconstructed from the curvature if not given; ``source``, ``licence``
    say where the geometry came from and under which terms.
    """

    name: str
    distance_m: np.ndarray
    curvature_1pm: np.ndarray
    closed: bool
    grade_rad: np.ndarray | None = None
    x_m: np.ndarray | None = None
    y_m: np.ndarray | None = None
    heading_rad: np.ndarray | None = None
    source: str = ""
    licence: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        s = _frozen_array(self.distance_m)
        k = _frozen_array(self.curvature_1pm)
        where = _where(self.source or self.name)
        if s.ndim != 1 or k.shape != s.shape:
            raise TrackError(f"{where}distance_m and curvature_1pm must be 1-D of equal length, "
                             f"got shapes {s.shape} and {k.shape}")
        n_min = 8 if self.closed else 2
        if len(s) < n_min:
            raise TrackError(f"{where}a {'closed' if self.closed else 'open'} track needs at least "
                             f"{n_min} grid points, got {len(s)}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(k))):
            raise TrackError(f"{where}distance_m/curvature_1pm contain NaN or inf")
        ds = s[1] - s[0]
        if s[0] != 0.0 or ds <= 0 or np.max(np.abs(np.diff(s) - ds)) > 1e-6 * max(ds, 1.0):
            raise TrackError(f"{where}distance_m must be a uniform grid starting at 0 "
                             f"(got s[0] = {s[0]}, steps {np.min(np.diff(s)):.6g}…{np.max(np.diff(s)):.6g})")
        object.__setattr__(self, "distance_m", s)
        object.__setattr__(self, "curvature_1pm", k)
        object.__setattr__(self, "closed", bool(self.closed))
        g = np.zeros_like(s) if self.grade_rad is None else _frozen_array(self.grade_rad)
        if g.shape != s.shape or not np.all(np.isfinite(g)) or np.any(np.abs(g) >= np.pi / 4):
            raise TrackError(f"{where}grade_rad must be finite, |θ| < π/4 and of the grid's length")
        object.__setattr__(self, "grade_rad", _frozen_array(g))
        need_xy = self.x_m is None or self.y_m is None
        psi, x, y = integrate_curvature(k, ds, self.closed) if (need_xy or self.heading_rad is None) \
            else (None, None, None)
        if need_xy:
            object.__setattr__(self, "x_m", _frozen_array(x[: len(s)]))
            object.__setattr__(self, "y_m", _frozen_array(y[: len(s)]))
        else:
            for nm in ("x_m", "y_m"):
                a = _frozen_array(getattr(self, nm))
                if a.shape != s.shape or not np.all(np.isfinite(a)):
                    raise TrackError(f"{where}{nm} must be finite and of the grid's length")
                object.__setattr__(self, nm, a)
        if self.heading_rad is None:
            object.__setattr__(self, "heading_rad", _frozen_array(psi[: len(s)]))
        else:
            h = _frozen_array(self.heading_rad)
            if h.shape != s.shape:
                raise TrackError(f"{where}heading_rad must be of the grid's length")
            object.__setattr__(self, "heading_rad", h)
        object.__setattr__(self, "meta", dict(self.meta))

    # -- basic properties -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of grid points."""
        return len(self.distance_m)

    @property
    def ds_m(self) -> float:
        """Grid spacing [m]."""
        return float(self.distance_m[1] - self.distance_m[0])

    @property
    def length_m(self) -> float:
        """Track length [m]: ``n·ds`` for a closed lap, ``(n-1)·ds`` for an open track."""
        return self.ds_m * (self.n if self.closed else self.n - 1)

    @property
    def radius_m(self) -> np.ndarray:
        """Signed radius 1/κ [m] (±inf on straights)."""
        with np.errstate(divide="ignore"):
            return 1.0 / self.curvature_1pm

    @property
    def min_radius_m(self) -> float:
        """Tightest radius on the track [m] (inf for a straight)."""
        kmax = float(np.max(np.abs(self.curvature_1pm)))
        return np.inf if kmax == 0 else 1.0 / kmax

    def heading_change_rad(self) -> float:
        """Total heading turn ∫κ ds [rad] with the grid's trapezoid rule (±2π for a closed lap)."""
        k = self.curvature_1pm
        if self.closed:
            return float(self.ds_m * k.sum())
        return float(self.ds_m * (k.sum() - 0.5 * (k[0] + k[-1])))

    def closure_gap_m(self) -> float:
        """Distance [m] between the start and the point reached by integrating κ over the lap (0 open)."""
        if not self.closed:
            return 0.0
        _, x, y = integrate_curvature(self.curvature_1pm, self.ds_m, True)
        return float(np.hypot(x[-1] - x[0], y[-1] - y[0]))

    def straights_m(self, curvature_tol_1pm: float = 1e-3) -> np.ndarray:
        """Lengths [m] of the runs with |κ| ≤ tol (radius ≥ 1 km by default), wrapping on closed laps.

        A run of m grid points counts m·ds (the grid cells it covers; half cells at an open track's
        ends), so a straight between two arcs is measured to within one cell.
        """
        flat = np.abs(self.curvature_1pm) <= curvature_tol_1pm
        if flat.all():
            return np.array([self.length_m])
        if self.closed:  # rotate so the array starts on a turn
            flat = np.roll(flat, -int(np.argmin(flat)))
        edges = np.diff(np.concatenate(([0], flat.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        length = (ends - starts).astype(float)  # each grid point stands for a cell of length ds …
        if not self.closed:  # … except the two end points of an open track (half cells)
            length -= 0.5 * (starts == 0) + 0.5 * (ends == self.n)
        return length * self.ds_m

    def summary(self) -> dict:
        """Length, tightest radius, longest straight, total turn, climb: a dict of floats."""
        st = self.straights_m()
        return {
            "name": self.name,
            "closed": self.closed,
            "length_m": self.length_m,
            "ds_m": self.ds_m,
            "n": self.n,
            "min_radius_m": self.min_radius_m,
            "longest_straight_m": float(st.max()) if len(st) else 0.0,
            "heading_change_rad": self.heading_change_rad(),
            "closure_gap_m": self.closure_gap_m(),
            "max_grade_rad": float(np.max(np.abs(self.grade_rad))),
        }

    # -- operations -------------------------------------------------------------------------------
    def curvature_at(self, s_m) -> np.ndarray:
        """κ [1/m] linearly interpolated at distances ``s_m`` (wrapped modulo the lap when closed)."""
        return self._interp(self.curvature_1pm, s_m)

    def _interp(self, values, s_m):
        s = np.asarray(s_m, float)
        if self.closed:
            grid = np.append(self.distance_m, self.length_m)
            return np.interp(np.mod(s, self.length_m), grid, np.append(values, values[0]))
        return np.interp(s, self.distance_m, values)

    def resample(self, ds_m: float) -> "Track":
        """Same track on a new grid of spacing ≈ ``ds_m``: κ and grade cell-averaged, x/y interpolated."""
        grid, ds = _grid(self.length_m, ds_m, self.closed)
        src = np.append(self.distance_m, self.length_m) if self.closed else self.distance_m

        def ext(a):
            return np.append(a, a[0]) if self.closed else a

        k = _cell_average(src, ext(self.curvature_1pm), grid, ds, self.closed, self.length_m)
        g = _cell_average(src, ext(self.grade_rad), grid, ds, self.closed, self.length_m)
        xe, ye = ext(self.x_m), ext(self.y_m)
        psi_end = self.heading_rad[0] + (self.heading_change_rad() if self.closed else 0.0)
        he = np.append(self.heading_rad, psi_end) if self.closed else self.heading_rad
        return replace(self, distance_m=grid, curvature_1pm=k, grade_rad=g,
                       x_m=np.interp(grid, src, xe), y_m=np.interp(grid, src, ye),
                       heading_rad=np.interp(grid, src, he))

    def repeat(self, n_laps: int, name: str | None = None) -> "Track":
        """Open track of ``n_laps`` consecutive laps of this closed lap (e.g. endurance: 22 km).

        Grid ``n_laps·n + 1`` points (the finish line repeats the start), heading unwrapped
        (+2π per lap), x/y repeated.
        """
        if not self.closed:
            raise TrackError(f"{_where(self.source or self.name)}repeat() needs a closed lap")
        n_laps = int(n_laps)
        if n_laps < 1:
            raise TrackError(f"n_laps must be ≥ 1, got {n_laps}")
        idx = np.append(np.tile(np.arange(self.n), n_laps), 0)
        lap = np.append(np.repeat(np.arange(n_laps), self.n), n_laps)
        turn = self.heading_change_rad()
        return Track(name=name or f"{self.name}_x{n_laps}",
                     distance_m=self.ds_m * np.arange(len(idx)),
                     curvature_1pm=self.curvature_1pm[idx], closed=False,
                     grade_rad=self.grade_rad[idx], x_m=self.x_m[idx], y_m=self.y_m[idx],
                     heading_rad=self.heading_rad[idx] + turn * lap, source=self.source,
                     licence=self.licence, meta={**self.meta, "laps": n_laps, "lap_length_m": self.length_m})

    def reversed(self) -> "Track":
        """The track driven the other way round (κ changes sign, grade changes sign)."""
        if self.closed:
            idx = np.concatenate(([0], np.arange(self.n - 1, 0, -1)))
        else:
            idx = np.arange(self.n - 1, -1, -1)
        return replace(self, name=f"{self.name}_reversed", curvature_1pm=-self.curvature_1pm[idx],
                       grade_rad=-self.grade_rad[idx], x_m=self.x_m[idx], y_m=self.y_m[idx],
                       heading_rad=self.heading_rad[idx] + np.pi)

    def to_curvature_csv(self, path) -> None:
        """Write ``distance_m,curvature_1pm,grade_rad`` (readable by :func:`load_track`).

        For a closed lap a last row at ``s = L`` repeating the start is written (the CSV convention).
        """
        s, k, g = self.distance_m, self.curvature_1pm, self.grade_rad
        if self.closed:
            s, k, g = np.append(s, self.length_m), np.append(k, k[0]), np.append(g, g[0])
        np.savetxt(path, np.column_stack([s, k, g]), delimiter=",", fmt="%.9g",
                   header="distance_m,curvature_1pm,grade_rad", comments="")


def _finish(name, grid, ds, kappa, closed, *, grade=None, x=None, y=None, heading=None, source="",
            licence="", smooth_window_m=0.0, check=True, close=True, heading_tol_rad=0.35,
            gap_tol_m=None, meta=None):
    """Common tail of the builders: smoothing, plausibility, loop closure, Track."""
    kappa = _savgol(kappa, ds, smooth_window_m, closed)
    if check:
        _check_plausible_curvature(kappa, ds, source or name)
    if closed and close:
        kappa = _close_loop(kappa, ds, source=source or name, heading_tol_rad=heading_tol_rad,
                            gap_tol_m=gap_tol_m)
    return Track(name=name, distance_m=grid, curvature_1pm=kappa, closed=closed, grade_rad=grade,
                 x_m=x, y_m=y, heading_rad=heading, source=source, licence=licence, meta=meta or {})


# --------------------------------------------------------------------------------------------------
# self-intersections
# --------------------------------------------------------------------------------------------------
def find_self_intersections(x_m, y_m, closed: bool) -> np.ndarray:
    """Pairs ``(i, j)`` (i < j) of non-adjacent polyline segments that cross or touch.

    Segment ``i`` joins point ``i`` to ``i+1`` (to point 0 for the last one of a closed polyline).
    Vectorised uniform-grid broad phase (cell ≈ 2 × median segment length; each segment is binned into
    every cell its bounding box covers), then an exact orientation test on the candidate pairs:
    ~O(n) for a track-like curve, no O(n²) Python loop.
    """
    p = np.column_stack([np.asarray(x_m, float), np.asarray(y_m, float)])
    n = len(p)
    if n < 4:
        return np.empty((0, 2), dtype=np.int64)
    nseg = n if closed else n - 1
    a = p[:nseg]
    b = p[(np.arange(nseg) + 1) % n]
    seglen = np.hypot(*(b - a).T)
    h = 2.0 * max(float(np.median(seglen)), 1e-9)
    lo = np.floor((np.minimum(a, b) - p.min(axis=0)) / h).astype(np.int64)
    hi = np.floor((np.maximum(a, b) - p.min(axis=0)) / h).astype(np.int64)
    nx = hi[:, 0] - lo[:, 0] + 1
    ny = hi[:, 1] - lo[:, 1] + 1
    cnt = nx * ny
    seg = np.repeat(np.arange(nseg), cnt)
    k = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cx = np.repeat(lo[:, 0], cnt) + k % np.repeat(nx, cnt)
    cy = np.repeat(lo[:, 1], cnt) + k // np.repeat(nx, cnt)
    key = cx * (int(hi[:, 1].max()) + 1) + cy
    order = np.argsort(key, kind="stable")
    key, seg = key[order], seg[order]
    ii, jj = [], []
    off = 1
    while off < len(key):
        same = key[:-off] == key[off:]
        if not same.any():
            break
        ii.append(seg[:-off][same])
        jj.append(seg[off:][same])
        off += 1
    if not ii:
        return np.empty((0, 2), dtype=np.int64)
    i = np.concatenate(ii)
    j = np.concatenate(jj)
    i, j = np.minimum(i, j), np.maximum(i, j)
    keep = (j - i > 1) & ~(closed & (i == 0) & (j == nseg - 1))
    pair = np.unique(i[keep] * nseg + j[keep])
    i, j = pair // nseg, pair % nseg
    if len(i) == 0:
        return np.empty((0, 2), dtype=np.int64)
    a1, b1, a2, b2 = a[i], b[i], a[j], b[j]

    def orient(o, q, r):
        return (q[:, 0] - o[:, 0]) * (r[:, 1] - o[:, 1]) - (q[:, 1] - o[:, 1]) * (r[:, 0] - o[:, 0])

    eps = 1e-12 * h * h
    d1, d2 = orient(a2, b2, a1), orient(a2, b2, b1)
    d3, d4 = orient(a1, b1, a2), orient(a1, b1, b2)
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & \
             (((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)))

    def on_seg(o, q, r):  # r within the bounding box of o-q
        return (np.minimum(o[:, 0], q[:, 0]) - 1e-12 <= r[:, 0]) & (r[:, 0] <= np.maximum(o[:, 0], q[:, 0]) + 1e-12) & \
               (np.minimum(o[:, 1], q[:, 1]) - 1e-12 <= r[:, 1]) & (r[:, 1] <= np.maximum(o[:, 1], q[:, 1]) + 1e-12)

    touch = ((np.abs(d1) <= eps) & on_seg(a2, b2, a1)) | ((np.abs(d2) <= eps) & on_seg(a2, b2, b1)) | \
            ((np.abs(d3) <= eps) & on_seg(a1, b1, a2)) | ((np.abs(d4) <= eps) & on_seg(a1, b1, b2))
    hit = proper | touch
    return np.column_stack([i[hit], j[hit]])


# --------------------------------------------------------------------------------------------------
# builders
# --------------------------------------------------------------------------------------------------
def from_xy(x_m, y_m, *, closed: bool, ds_m: float = 0.5, name: str = "xy", z_m=None,
            position_noise_m: float = 0.0, smooth_window_m: float = 0.0, source: str = "",
            licence: str = "", check_intersections: bool = True, rows=None, row_label: str = "row",
            meta=None) -> Track:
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


WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)


def _lla_to_ecef(lat, lon, alt):
    sl, cl = np.sin(lat), np.cos(lat)
    nrad = WGS84_A_M / np.sqrt(1.0 - _E2 * sl * sl)
    return ((nrad + alt) * cl * np.cos(lon), (nrad + alt) * cl * np.sin(lon),
            (nrad * (1.0 - _E2) + alt) * sl)


def lla_to_enu(lat_deg, lon_deg, alt_m=None, lat0_deg=None, lon0_deg=None, alt0_m=None):
    """WGS-84 geodetic → local East-North-Up [m] about (lat0, lon0, alt0) (default: first point).

    Exact ECEF rotation: ``e = −sinλ₀ΔX + cosλ₀ΔY``, ``n = −sinφ₀cosλ₀ΔX − sinφ₀sinλ₀ΔY + cosφ₀ΔZ``,
    ``u = cosφ₀cosλ₀ΔX + cosφ₀sinλ₀ΔY + sinφ₀ΔZ``.
    """
    lat = np.radians(np.asarray(lat_deg, float))
    lon = np.radians(np.asarray(lon_deg, float))
    alt = np.zeros_like(lat) if alt_m is None else np.asarray(alt_m, float)
    lat0 = lat.flat[0] if lat0_deg is None else np.radians(lat0_deg)
    lon0 = lon.flat[0] if lon0_deg is None else np.radians(lon0_deg)
    alt0 = alt.flat[0] if alt0_m is None else float(alt0_m)
    x, y, z = _lla_to_ecef(lat, lon, alt)
    x0, y0, z0 = _lla_to_ecef(lat0, lon0, alt0)
    dx, dy, dz = x - x0, y - y0, z - z0
    sl0, cl0, so0, co0 = np.sin(lat0), np.cos(lat0), np.sin(lon0), np.cos(lon0)
    e = -so0 * dx + co0 * dy
    nn = -sl0 * co0 * dx - sl0 * so0 * dy + cl0 * dz
    u = cl0 * co0 * dx + cl0 * so0 * dy + sl0 * dz
    return e, nn, u


def enu_to_lla(e_m, n_m, u_m, lat0_deg, lon0_deg, alt0_m=0.0):
    """Local East-North-Up [m] → WGS-84 (lat_deg, lon_deg, alt_m); inverse of :func:`lla_to_enu`."""
    e, nn, u = (np.asarray(v, float) for v in (e_m, n_m, u_m))
    lat0, lon0 = np.radians(lat0_deg), np.radians(lon0_deg)
    x0, y0, z0 = _lla_to_ecef(lat0, lon0, alt0_m)
    sl0, cl0, so0, co0 = np.sin(lat0), np.cos(lat0), np.sin(lon0), np.cos(lon0)
    x = x0 - so0 * e - sl0 * co0 * nn + cl0 * co0 * u
    y = y0 + co0 * e - sl0 * so0 * nn + cl0 * so0 * u
    z = z0 + cl0 * nn + sl0 * u
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - _E2))
    for _ in range(6):
        nrad = WGS84_A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
        alt = p / np.cos(lat) - nrad
        lat = np.arctan2(z, p * (1.0 - _E2 * nrad / (nrad + alt)))
    nrad = WGS84_A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    alt = p / np.cos(lat) - nrad
    return np.degrees(lat), np.degrees(lon), alt


def from_gps(lat_deg, lon_deg, *, closed: bool, alt_m=None, ds_m: float = 0.5, name: str = "gps",
             position_noise_m: float = 0.3, smooth_window_m: float = 10.0, min_spacing_m: float = 0.5,
             source: str = "", licence: str = "", meta=None) -> Track:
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


def from_curvature(distance_m, curvature_1pm, *, closed: bool, ds_m: float = 0.5,
                   name: str = "curvature", grade_rad=None, smooth_window_m: float = 0.0,
                   source: str = "", licence: str = "", rows=None, row_label: str = "row",
                   column: str = "curvature_1pm", heading_tol_rad: float = 0.35, gap_tol_m=None,
                   meta=None) -> Track:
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
    cols = (("distance_m", d), (column, k))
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


def from_speed_yaw(time_s, speed_mps, yaw_rate_radps, *, closed: bool = False, ds_m: float = 0.5,
                   name: str = "logged", min_speed_mps: float = 3.0, smooth_window_m: float = 3.0,
                   source: str = "", licence: str = "", heading_tol_rad: float = 0.6,
                   gap_tol_m=None, estimate_gyro_bias: bool = True, meta=None) -> Track:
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
def _element_pieces(elements, source=""):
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
    pieces = []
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


def from_elements(elements, *, closed: bool, ds_m: float = 0.5, name: str = "elements",
                  smooth_window_m: float = 0.0, source: str = "", licence: str = "", meta=None,
                  gap_tol_m=None) -> Track:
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
        def big(s):
            q = np.floor(s / length)
            return np.interp(s - q * length, knots, psi_k) + q * psi_k[-1]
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


# file and bundled-track loading live in models.track_io (which uses the builders above); these
# wrappers import it lazily so that either module can be imported first.
def load_track(name_or_path, ds_m: float | None = None, **kwargs) -> Track:
    """Bundled track by name or a track file; see :func:`models.track_io.load_track`."""
    from models.track_io import load_track as _load

    return _load(name_or_path, ds_m, **kwargs)


def available_tracks(tracks_dir=None) -> list[str]:
    """Names of the bundled tracks; see :func:`models.track_io.available_tracks`."""
    from models.track_io import available_tracks as _avail

    return _avail(tracks_dir)


def track_from_config(cfg) -> Track:
    """Track from a Hydra ``track`` node; see :func:`models.track_io.track_from_config`."""
    from models.track_io import track_from_config as _from_cfg

    return _from_cfg(cfg)
