"""Track geometry: the :class:`Track` object (a driven line on a uniform distance grid) and the
discrete geometry every builder shares (curvature integration, grids, smoothing, loop
closure, plausibility, self-intersections). Builders: :mod:`models.track_builders`; geodesy:
:mod:`models.track_geodesy`; files and bundled tracks: :mod:`models.track_io`;
:mod:`models.track` re-exports them all.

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

Size (~530 lines, over the ~500 guideline): the Track object and the grid operations every
builder uses; the builders, geodesy and IO are already apart.
"""


from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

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
def integrate_curvature(curvature_1pm: npt.ArrayLike, ds_m: float, closed: bool, x0_m: float = 0.0,
                        y0_m: float = 0.0, heading0_rad: float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _cell_average(d_m: npt.ArrayLike, values: npt.ArrayLike, grid_m: np.ndarray, ds_m: float, closed: bool,
                  length_m: float) -> np.ndarray:
    """Average of a piecewise-linear signal v(d) over the cells [s_i − ds/2, s_i + ds/2].

    Conserves ∫v ds (the heading turn when v = κ) for any input spacing, dense or sparse.
    """
    d = np.asarray(d_m, float)
    v = np.asarray(values, float)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(d))))
    if closed:
        total = cum[-1]

        def big_v(s: np.ndarray) -> np.ndarray:  # periodic continuation of the integral
            q = np.floor((s - d[0]) / length_m)
            integral: np.ndarray = np.interp(s - q * length_m, d, cum) + q * total
            return integral

        periodic: np.ndarray = (big_v(grid_m + 0.5 * ds_m) - big_v(grid_m - 0.5 * ds_m)) / ds_m
        return periodic
    lo = np.clip(grid_m - 0.5 * ds_m, d[0], d[-1])
    hi = np.clip(grid_m + 0.5 * ds_m, d[0], d[-1])
    mean: np.ndarray = (np.interp(hi, d, cum) - np.interp(lo, d, cum)) / (hi - lo)
    return mean


def _savgol(values: np.ndarray, ds_m: float, window_m: float | None, closed: bool) -> np.ndarray:
    """Savitzky–Golay smoothing (order 2) with a window of ``window_m`` metres; no-op if 0."""
    if not window_m or window_m <= 0:
        return np.asarray(values, float)
    w = int(round(window_m / ds_m)) | 1  # odd
    n = len(values)
    if w < 5:
        return np.asarray(values, float)
    if w > n:
        w = n if n % 2 else n - 1
    from scipy.signal import savgol_filter  # 0.6 s to import: only when a track is smoothed

    smoothed: np.ndarray = savgol_filter(values, w, 2, mode="wrap" if closed else "interp")
    return smoothed


def _closure_residual(k: np.ndarray, ds: float, turns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    psi, x, y = integrate_curvature(k, ds, True)
    return np.array([TWO_PI * turns - (psi[-1] - psi[0]), x[0] - x[-1], y[0] - y[-1]]), x, y


def _close_loop(curvature_1pm: npt.ArrayLike, ds_m: float, *, source: str = "", heading_tol_rad: float = 0.35,
                gap_tol_m: float | None = None, iterations: int = 8) -> np.ndarray:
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


def _check_plausible_curvature(curvature_1pm: npt.ArrayLike, ds_m: float, source: str,
                               what: str = "curvature") -> None:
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
def _filled(a: np.ndarray | None) -> np.ndarray:
    """A :class:`Track` array field that ``__post_init__`` always fills (``None`` only as an argument)."""
    if a is None:  # pragma: no cover - __post_init__ sets grade_rad, x_m, y_m and heading_rad
        raise TrackError("Track array field not filled in")
    return a


def _frozen_array(a: npt.ArrayLike) -> np.ndarray:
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
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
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
        if need_xy or self.heading_rad is None:
            psi, x, y = integrate_curvature(k, ds, self.closed)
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

    def summary(self) -> dict[str, Any]:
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
            "max_grade_rad": float(np.max(np.abs(_filled(self.grade_rad)))),
        }

    # -- operations -------------------------------------------------------------------------------
    def curvature_at(self, s_m: npt.ArrayLike) -> np.ndarray:
        """κ [1/m] linearly interpolated at distances ``s_m`` (wrapped modulo the lap when closed)."""
        return self._interp(self.curvature_1pm, s_m)

    def _interp(self, values: np.ndarray, s_m: npt.ArrayLike) -> np.ndarray:
        s = np.asarray(s_m, float)
        if self.closed:
            grid = np.append(self.distance_m, self.length_m)
            wrapped: np.ndarray = np.interp(np.mod(s, self.length_m), grid, np.append(values, values[0]))
            return wrapped
        inside: np.ndarray = np.interp(s, self.distance_m, values)
        return inside

    def resample(self, ds_m: float) -> Track:
        """Same track on a new grid of spacing ≈ ``ds_m``: κ and grade cell-averaged, x/y interpolated."""
        grid, ds = _grid(self.length_m, ds_m, self.closed)
        src = np.append(self.distance_m, self.length_m) if self.closed else self.distance_m

        def ext(a: np.ndarray | None) -> np.ndarray:
            a = _filled(a)
            return np.append(a, a[0]) if self.closed else a

        k = _cell_average(src, ext(self.curvature_1pm), grid, ds, self.closed, self.length_m)
        g = _cell_average(src, ext(self.grade_rad), grid, ds, self.closed, self.length_m)
        xe, ye = ext(self.x_m), ext(self.y_m)
        heading = _filled(self.heading_rad)
        psi_end = heading[0] + (self.heading_change_rad() if self.closed else 0.0)
        he = np.append(heading, psi_end) if self.closed else heading
        return replace(self, distance_m=grid, curvature_1pm=k, grade_rad=g,
                       x_m=np.interp(grid, src, xe), y_m=np.interp(grid, src, ye),
                       heading_rad=np.interp(grid, src, he))

    def repeat(self, n_laps: int, name: str | None = None) -> Track:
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
                     grade_rad=_filled(self.grade_rad)[idx], x_m=_filled(self.x_m)[idx],
                     y_m=_filled(self.y_m)[idx], heading_rad=_filled(self.heading_rad)[idx] + turn * lap,
                     source=self.source, licence=self.licence,
                     meta={**self.meta, "laps": n_laps, "lap_length_m": self.length_m})

    def reversed(self) -> Track:
        """The track driven the other way round (κ changes sign, grade changes sign)."""
        if self.closed:
            idx = np.concatenate(([0], np.arange(self.n - 1, 0, -1)))
        else:
            idx = np.arange(self.n - 1, -1, -1)
        return replace(self, name=f"{self.name}_reversed", curvature_1pm=-self.curvature_1pm[idx],
                       grade_rad=-_filled(self.grade_rad)[idx], x_m=_filled(self.x_m)[idx],
                       y_m=_filled(self.y_m)[idx], heading_rad=_filled(self.heading_rad)[idx] + np.pi)

    def to_curvature_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``distance_m,curvature_1pm,grade_rad`` (readable by :func:`load_track`).

        For a closed lap a last row at ``s = L`` repeating the start is written (the CSV convention).
        """
        s, k, g = self.distance_m, self.curvature_1pm, _filled(self.grade_rad)
        if self.closed:
            s, k, g = np.append(s, self.length_m), np.append(k, k[0]), np.append(g, g[0])
        np.savetxt(path, np.column_stack([s, k, g]), delimiter=",", fmt="%.9g",
                   header="distance_m,curvature_1pm,grade_rad", comments="")



# --------------------------------------------------------------------------------------------------
# self-intersections
# --------------------------------------------------------------------------------------------------
def find_self_intersections(x_m: npt.ArrayLike, y_m: npt.ArrayLike, closed: bool) -> np.ndarray:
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

    def orient(o: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        cross: np.ndarray = (q[:, 0] - o[:, 0]) * (r[:, 1] - o[:, 1]) - (q[:, 1] - o[:, 1]) * (r[:, 0] - o[:, 0])
        return cross

    eps = 1e-12 * h * h
    d1, d2 = orient(a2, b2, a1), orient(a2, b2, b1)
    d3, d4 = orient(a1, b1, a2), orient(a1, b1, b2)
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & \
             (((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)))

    def on_seg(o: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:  # r within the bounding box of o-q
        inside: np.ndarray = ((np.minimum(o[:, 0], q[:, 0]) - 1e-12 <= r[:, 0])
                              & (r[:, 0] <= np.maximum(o[:, 0], q[:, 0]) + 1e-12)
                              & (np.minimum(o[:, 1], q[:, 1]) - 1e-12 <= r[:, 1])
                              & (r[:, 1] <= np.maximum(o[:, 1], q[:, 1]) + 1e-12))
        return inside

    touch = ((np.abs(d1) <= eps) & on_seg(a2, b2, a1)) | ((np.abs(d2) <= eps) & on_seg(a2, b2, b1)) | \
            ((np.abs(d3) <= eps) & on_seg(a1, b1, a2)) | ((np.abs(d4) <= eps) & on_seg(a1, b1, b2))
    hit = proper | touch
    return np.column_stack([i[hit], j[hit]])
