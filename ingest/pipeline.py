"""Ingest of one test-day folder: manifest -> readers -> mapping -> checks -> merge -> laps
-> Parquet + catalog. One bad file never stops the other runs."""
from __future__ import annotations

import functools
import hashlib
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ingest import catalog as catalog_mod
from ingest import derived_speed, logger_metadata, plausibility, resample, run_files, run_laps, store, validate
from ingest.cell_sign import apply_current_sign
from ingest.imu_mounting import apply_imu
from ingest.mapping import MappedFile, map_table
from ingest.problems import IngestError, Problem
from ingest.profiles import load_profile, profile_label
from ingest.readers import read_file
from ingest.schema import CORNER_SPECS, CORNERS, SPECS, spec_for
from ingest.starttime import start_time
from ingest.testday import MANIFEST_NAME, Manifest, RunSpec, load_manifest
from ingest.units import default_units

# bump when processing changes so runs re-ingest (3: CAN recovery, MF4 frames through one decoder, time spans)
INGEST_VERSION = 3


@dataclass
class RunResult:
    run: str
    status: str  # 'ingested' | 'unchanged' | 'failed'
    parquet: str | None = None
    n_samples: int = 0
    problems: list[Problem] = field(default_factory=list)


@dataclass
class IngestReport:
    """What an ingest did: per run status, every problem, where outputs went."""

    testday: str
    raw_dir: str
    catalog_path: str
    processed_dir: str
    runs: list[RunResult] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)  # all, including test-day level
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return not any(p.severity == "error" for p in self.problems)

    def by_status(self, status: str) -> list[str]:
        return [r.run for r in self.runs if r.status == status]

    def as_dict(self) -> dict:
        """JSON-ready form (for a DVC metrics file or the report stage)."""
        return {"testday": self.testday, "raw_dir": self.raw_dir, "catalog_path": self.catalog_path,
                "processed_dir": self.processed_dir, "ok": self.ok, "elapsed_s": self.elapsed_s,
                "runs": [{"run": r.run, "status": r.status, "parquet": r.parquet, "n_samples": r.n_samples}
                         for r in self.runs],
                "n_problems": {s: sum(p.severity == s for p in self.problems) for s in ("error", "warning", "info")},
                "problems": [p.as_dict() for p in self.problems]}

    def summary(self) -> str:
        lines = [(f"test day {self.testday}: {len(self.by_status('ingested'))} ingested, "
                  f"{len(self.by_status('unchanged'))} unchanged, {len(self.by_status('failed'))} failed, "
                  f"{len(self.problems)} problem(s) in {self.elapsed_s:.2f} s")]
        lines += [f"  {r.status:9s} {r.run}" + (f" ({r.n_samples} samples)" if r.n_samples else "") for r in self.runs]
        lines += ["  " + p.text() for p in self.problems]
        return "\n".join(lines)


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes (cached while its size and mtime stay the same)."""
    st = Path(path).stat()
    return _sha256(str(path), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=4096)
def _sha256(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while b := fh.read(1 << 20):
            h.update(b)
    return h.hexdigest()


def ingest_testday(raw_dir: Path | str, processed_root: Path | str = "data/processed",
                   catalog_path: Path | str = "data/catalog.duckdb", *, profile_dir: Path | str | None = None,
                   force: bool = False) -> IngestReport:
    """:func:`_ingest_testday_unguarded`, but no exception escapes: an unforeseen failure of the
    day (a crash in manifest loading, the catalog, the file system) is its problem record."""
    try:
        return _ingest_testday_unguarded(raw_dir, processed_root, catalog_path, profile_dir=profile_dir, force=force)
    except Exception as exc:  # noqa: BLE001 -- one test day never stops the others
        name = Path(raw_dir).resolve().name
        msg = str(exc).splitlines()[0][:300] if str(exc) else ""
        p = Problem("error", "ingest_failed", f"test day not ingested: {type(exc).__name__}: {msg}",
                    file=MANIFEST_NAME)
        report = IngestReport(testday=name, raw_dir=str(raw_dir), catalog_path=str(catalog_path),
                              processed_dir=str(processed_root))
        report.problems.append(p)
        try:  # record it if the catalog can take it (it may be the catalog that failed)
            with catalog_mod.open_for_update(catalog_path) as cat:
                cat.delete_testday_problems(name)
                cat.insert_problems(name, [p])
        except Exception as cat_exc:  # noqa: BLE001
            p.message += f" (and not recorded in the catalog: {type(cat_exc).__name__})"
        return report


def _ingest_testday_unguarded(raw_dir: Path | str, processed_root: Path | str = "data/processed",
                              catalog_path: Path | str = "data/catalog.duckdb", *,
                              profile_dir: Path | str | None = None, force: bool = False) -> IngestReport:
    """Ingest ``raw_dir`` (a test-day folder with ``testday.yaml``).

    Writes ``<processed_root>/<testday>/<run>.parquet`` for each run that ingests and updates
    the catalog atomically. Runs whose inputs (file hashes, profiles, DBCs, manifest entry)
    are unchanged since the last ingest are skipped unless ``force``. Raw files are only read.
    """
    t_start = time.perf_counter()
    raw_dir = Path(raw_dir)
    processed_root = Path(processed_root)
    units = default_units()
    report = IngestReport(testday=raw_dir.resolve().name, raw_dir=str(raw_dir), catalog_path=str(catalog_path),
                          processed_dir=str(processed_root))
    try:
        manifest, mproblems = load_manifest(raw_dir)
    except IngestError as exc:  # the manifest itself is unusable: record and stop this test day
        report.problems.append(exc.problem)
        with catalog_mod.open_for_update(catalog_path) as cat:
            cat.delete_testday_problems(report.testday)
            cat.insert_problems(report.testday, [exc.problem])
        report.elapsed_s = time.perf_counter() - t_start
        return report
    report.testday = manifest.testday
    report.problems.extend(mproblems)
    outdir = processed_root / manifest.testday
    staging = run_files.staging_dir(processed_root)  # .ingest-<pid>-...: a later run removes it if we die
    records: dict[str, dict] = {}
    committed: dict[str, str] | None = None
    report.problems.extend(_duplicate_content(manifest))
    mproblems = mproblems + [p for p in report.problems if p.code == "duplicate_content"]
    try:
        with catalog_mod.open_for_update(catalog_path) as cat:
            other = cat.raw_dir_of(manifest.testday)
            # a clash only if the other folder still exists (else the test day was moved)
            if other is not None and other != str(raw_dir.resolve()) and (Path(other) / MANIFEST_NAME).is_file():
                here = str(raw_dir.resolve() / MANIFEST_NAME)  # this folder's manifest: one record per folder
                p = Problem("error", "testday_clash", f"test day id {manifest.testday!r} of {raw_dir.resolve()} is "
                            f"already catalogued from {other}; give this folder its own 'testday' id. Nothing "
                            "ingested", file=here)
                report.problems = [p]
                cat.delete_problems_from(manifest.testday, "testday_clash", here)  # replaced, never piled up
                cat.insert_problems(manifest.testday, [p])
                report.elapsed_s = time.perf_counter() - t_start
                return report
            # leftovers of killed ingests: dead processes' staging, files the committed catalog does not name
            run_files.remove_stale_staging(processed_root)
            run_files.sync_view(processed_root, manifest.testday, cat.run_files_of(manifest.testday))
            for rs in manifest.runs:
                res, rec = _ingest_run(manifest, rs, cat, outdir, staging, units, profile_dir, force)
                report.runs.append(res)
                report.problems.extend(res.problems)
                if res.status == "unchanged":
                    continue
                cat.delete_run(manifest.testday, rs.run)
                if rec is not None:
                    records[rs.run] = rec
                    cat.insert_run(manifest.testday, rec)
                cat.insert_problems(manifest.testday, res.problems)
            # runs invalid in the manifest: their old rows go, their problems are recorded
            failed_in_manifest = {p.run for p in mproblems if p.run}
            for run in sorted(failed_in_manifest):
                cat.delete_run(manifest.testday, run)
                report.runs.append(RunResult(run=run, status="failed",
                                             problems=[p for p in mproblems if p.run == run]))
                cat.insert_problems(manifest.testday, [p for p in mproblems if p.run == run])
            listed = {r.run for r in manifest.runs} | failed_in_manifest
            for old in cat.runs_of(manifest.testday):
                if old not in listed:  # no longer in the manifest
                    cat.delete_run(manifest.testday, old)
            cat.delete_testday_problems(manifest.testday)
            cat.insert_problems(manifest.testday, [p for p in mproblems if not p.run])
            cat.upsert_testday(manifest.attributes(), str(raw_dir.resolve()),
                               sha256_file(raw_dir / MANIFEST_NAME))
            # new content goes to its own content-named file (no file the committed catalog names
            # changes); the catalog's os.replace is the one switch (run_files.py)
            for run, rec in records.items():
                run_files.place(staging / f"{run}.parquet", Path(rec["parquet_abspath"]))
            committed = cat.run_files_of(manifest.testday)
        if committed is not None:  # <testday>/<run>.parquet: links to what the committed catalog names
            run_files.sync_view(processed_root, manifest.testday, committed)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    report.elapsed_s = time.perf_counter() - t_start
    return report


def _duplicate_content(manifest: Manifest) -> list[Problem]:
    """A warning for each log listed twice under different names (same SHA-256)."""
    seen: dict[str, str] = {}
    out = []
    for rs in manifest.runs:
        for fs in rs.files:
            h = sha256_file(fs.abspath)
            if h in seen:
                out.append(Problem("warning", "duplicate_content", f"same content (SHA-256 {h[:12]}…) as "
                                   f"{seen[h]}: the log is listed twice", file=fs.path))
            else:
                seen[h] = fs.path
    return out


def _run_hash(manifest: Manifest, rs: RunSpec, file_info: list[dict]) -> str:
    doc = {"version": INGEST_VERSION, "attributes": rs.attributes(), "files": file_info,
           "laps": {"start_finish": manifest.start_finish, "lap_length_m": manifest.lap_length_m,
                    "exclude_laps": {str(k): v for k, v in sorted(rs.exclude_laps.items())}},
           "testday": manifest.attributes(),  # stored in the run's metadata, so part of its content
           "corners": list(manifest.driven_corners),
           "units": sha256_file(Path(__file__).resolve().parents[1] / "conf" / "units.yaml"),
           "plausibility": plausibility.config_sha256(manifest.vehicle, raw_root=Path(manifest.root).parent)}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def _ingest_run(manifest: Manifest, rs: RunSpec, cat, outdir: Path, staging: Path, units, profile_dir, force):
    res = RunResult(run=rs.run, status="failed")
    problems: list[Problem] = []
    try:
        profiles, file_info = [], []
        for fs in rs.files:
            prof = load_profile(fs.logger, profile_dir)
            dbc = list(fs.dbc_abspaths) or list(prof.dbc_paths) or None  # several DBCs are merged in order
            dbc_labels = list(fs.dbcs) or [str(d) for d in prof.dbc_paths]
            dbc_sha = [sha256_file(d) if Path(d).is_file() else None for d in dbc or ()]
            info = {"path": fs.path, "logger": fs.logger, "format": prof.format, "profile_sha256": prof.sha256,
                    "profile": profile_label(prof.path), "entry_sha256": fs.entry_sha256,
                    "sha256": sha256_file(fs.abspath), "size_bytes": fs.abspath.stat().st_size,
                    "dbc": ", ".join(dbc_labels) or None,
                    "dbc_sha256": (dbc_sha[0] if len(dbc_sha) == 1 else dbc_sha) if dbc_sha else None,
                    "time_offset_s": fs.time_offset_s}
            profiles.append((fs, prof, dbc))
            file_info.append(info)
        h = _run_hash(manifest, rs, file_info)
        old_hash, old_path = cat.run_hash(manifest.testday, rs.run)
        if not force and old_hash == h and old_path and Path(old_path).is_file():
            res.status = "unchanged"
            res.parquet = old_path
            res.problems = cat.problems_of(manifest.testday, rs.run)  # still true: same inputs
            return res, None
        mapped: list[MappedFile] = []
        vehicle, vproblem = plausibility.vehicle_or_problem(manifest.vehicle, Path(manifest.root).parent)
        problems.extend([vproblem] if vproblem else [])
        headers: list[tuple[dict, float]] = []  # (logger metadata, shift of the file's clock onto the run's)
        for fs, prof, dbc in profiles:
            found: list[Problem] = []  # what the reader and mapping saw before a fatal problem
            try:
                tab = read_file(fs, prof, dbc)
                md, md_problems = logger_metadata.of_file(tab.meta, fs.path)
                found = tab.problems + md_problems
                m = map_table(tab, prof, units, fs.path, fs.time_offset_s)
                found = m.problems
                apply_imu(m, prof.imu)  # profile imu: block -> vehicle-frame IMU axes
                m = validate.check_time(m)
                validate.check_gaps(m)
                validate.check_ranges(m)
                plausibility.check_file(m, plausibility.build_limits(vehicle, rs.attributes(), prof, manifest.vehicle))
                problems.extend(m.problems + md_problems)
                mapped.append(m)
                if md is not None:
                    headers.append((md, fs.time_offset_s - float(tab.meta.get("time_origin_s", 0.0))))
            except IngestError as exc:
                problems.extend(found)
                problems.append(exc.problem)
        if len(mapped) < len(rs.files):
            problems.append(Problem("error", "run_failed", f"run not ingested: {len(rs.files) - len(mapped)} of its "
                                    f"{len(rs.files)} file(s) could not be read",
                                    file=", ".join(f.path for f in rs.files)))
            raise _Abort
        time_s, cols, prov = _merge(mapped, problems)
        if rs.kind == "track":  # a bus-only log: speed from the driven motors (derived_speed.py)
            problems.extend(derived_speed.add_speed_from_motors(cols, prov, manifest.driven_corners, vehicle,
                                                                manifest.vehicle, ", ".join(m.file for m in mapped)))
        problems.extend(validate.check_required(cols, rs.kind, manifest.driven_corners, [m.file for m in mapped],
                                                profiles=sorted({str(p.path) for _, p, _ in profiles})))
        problems.extend(validate.absent_optional(cols, rs.kind, manifest.driven_corners, [m.file for m in mapped]))
        kind_meta = _kind_metadata(rs, mapped, cols, prov, problems)
        if any(p.severity == "error" for p in problems):
            raise _Abort
        lap_rows, lap_methods, lap_method = [], {}, None
        if rs.kind == "track":
            markers, marker_file = run_laps.logger_crossings(headers, time_s)
            rl = run_laps.laps_of_run(time_s, cols, manifest.start_finish, manifest.lap_length_m, markers,
                                      rs.exclude_laps, ", ".join(m.file for m in mapped))
            problems.extend(rl.problems)
            if rl.number is None:
                problems.append(Problem("warning", "no_laps", "no lap segmentation possible: no lap markers in the "
                                        "logger header, no lap/beacon channel, no start_finish lat/lon for the GPS "
                                        "trace, no lap_length_m for distance", file=", ".join(m.file for m in mapped)))
            else:
                lap_rows, lap_methods, lap_method = rl.as_dicts(), rl.methods, rl.method
                if "lap" not in cols:
                    cols["lap"] = rl.number
                    how = f"{rl.method} of {marker_file}" if rl.method == "logger markers" else rl.method
                    prov["lap"] = {"source_file": None, "source_name": None, "source_unit": None, "unit": "count",
                                   "conversion": f"derived: lap segmentation by {how}"}
        df = _frame(time_s, cols)
        qc_masks = derived_speed.with_source_masks(plausibility.run_masks(mapped, time_s, cols), prov)
        df = plausibility.add_mask_columns(df, qc_masks)
        unit_of = {k: v.get("unit") for k, v in prov.items()}
        n = len(df)
        dur = float(time_s[-1] - time_s[0])
        start = start_time(mapped)
        meta = {"lapcal_ingest_version": INGEST_VERSION, **rs.attributes(), **start, "testday": manifest.testday,
                "testday_attributes": manifest.attributes(), "files": file_info, "channels": prov,
                **kind_meta, "laps": lap_rows, "lap_method": lap_method, "lap_methods_compared": lap_methods,
                "logger_metadata": [md for md, _ in headers], "content_sha256": h, "n_samples": n,
                "quality": plausibility.summary(mapped, qc_masks),
                "warnings": [p.as_dict() for p in problems]}
        store.write_run(staging / f"{rs.run}.parquet", df, meta, unit_of)
        final = store.run_path(outdir.parent, manifest.testday, rs.run)  # the view link (ids checked)
        content_file = run_files.store_path(outdir.parent, manifest.testday, rs.run, h)
        channels = []
        for name in df.columns:
            if plausibility.is_mask_column(name):
                continue
            v = df[name].to_numpy(dtype=np.float64)
            ok = np.isfinite(v)
            p = prov.get(name, {})
            channels.append({"channel": name, "unit": p.get("unit"), "source_file": p.get("source_file"),
                             "source_name": p.get("source_name"), "source_unit": p.get("source_unit"),
                             "conversion": p.get("conversion"), "canonical": spec_for(name) is not None,
                             "n_samples": n, "n_valid": int(ok.sum()),
                             "min": float(v[ok].min()) if ok.any() else None,
                             "max": float(v[ok].max()) if ok.any() else None,
                             "mean": float(v[ok].mean()) if ok.any() else None})
        rec = {"attributes": rs.attributes(), "n_samples": n, "duration_s": dur, **start,
               "sample_rate_hz": (n - 1) / dur if dur > 0 else None,
               "parquet_path": f"{manifest.testday}/{rs.run}.parquet", "parquet_abspath": str(content_file.resolve()),
               "content_sha256": h, "metadata": {k: v for k, v in meta.items() if k != "warnings"},
               "files": file_info, "channels": channels, "laps": lap_rows,
               "logger_metadata": [md for md, _ in headers]}
        res.status, res.parquet, res.n_samples = "ingested", str(final), n
        return _finish(res, problems, rs.run), rec
    except _Abort:
        return _finish(res, problems, rs.run), None
    except IngestError as exc:
        problems.append(exc.problem)
        return _finish(res, problems, rs.run), None
    except Exception as exc:  # noqa: BLE001 -- a reader bug or an unforeseen corruption: record, never crash the day
        problems.append(Problem("error", "internal", f"unexpected {type(exc).__name__}: {exc}",
                                file=", ".join(f.path for f in rs.files)))
        return _finish(res, problems, rs.run), None


def _kind_metadata(rs: RunSpec, mapped: list[MappedFile], cols: dict, prov: dict, problems: list[Problem]) -> dict:
    """Run metadata that depends on the kind: ``time_base`` ("row_index" when the first file has no
    time column, CONTRACTS 1; else "time") and, for cell runs, the current sign found (the
    current is made discharge-positive in ``cols``)."""
    out: dict[str, object] = {"time_base": "row_index" if mapped[0].meta.get("time_base") == "row_index" else "time"}
    if rs.kind == "cell":
        finding, found = apply_current_sign(cols, rs.current_sign, ", ".join(m.file for m in mapped))
        problems.extend(found)
        out["current_sign_found"] = finding.as_dict()
        if finding.flipped and "cell_current_a" in prov:
            p = prov["cell_current_a"]
            flip = f"sign flipped to discharge positive ({finding.reason})"
            p["conversion"] = "; ".join(x for x in (p.get("conversion"), flip) if x and x != "none")
    return out


class _Abort(Exception):
    pass


def _finish(res: RunResult, problems: list[Problem], run: str) -> RunResult:
    for p in problems:
        p.run = run
    res.problems = problems
    return res


def _merge(mapped: list[MappedFile], problems: list[Problem]):
    """Channels of all files of a run on the first file's time base."""
    base = mapped[0]
    t = base.time_s
    cols = dict(base.columns)
    prov = dict(base.provenance)
    step = float(np.median(np.diff(t)))
    for m in mapped[1:]:
        timeout = resample.default_timeout(m.time_s, step)
        lo, hi = float(m.time_s[0]), float(m.time_s[-1])
        if lo > t[0] + 5 * step or hi < t[-1] - 5 * step:
            problems.append(Problem("warning", "partial_overlap", f"covers {lo:.6g}-{hi:.6g} s of the run's "
                                    f"{t[0]:.6g}-{t[-1]:.6g} s ({base.file} time base); outside that its channels "
                                    "are NaN (check time_offset_s in testday.yaml)", file=m.file))
        for name, v in m.columns.items():
            if name in cols:
                problems.append(Problem("warning", "duplicate_channel",
                                        f"channel also comes from {prov[name]['source_file']}; this file's copy is "
                                        "not used", file=m.file, channel=name))
                continue
            spec = spec_for(name)
            mode = spec.interp if spec else "linear"
            cols[name] = resample.align(m.time_s, v, t, mode, timeout)
            p = dict(m.provenance[name])
            p["conversion"] = "; ".join(x for x in (p.get("conversion"), f"{mode} onto {base.file} time base")
                                        if x and x != "none")
            prov[name] = p
    return t, cols, prov


_ORDER = {name: i for i, name in enumerate(list(SPECS) + [f"{b}_{c}" for b in CORNER_SPECS for c in CORNERS])}


def _frame(time_s: np.ndarray, cols: dict) -> pd.DataFrame:
    names = sorted(cols, key=lambda n: (0, _ORDER[n]) if n in _ORDER else (1, n))
    data = {"time_s": time_s}
    data.update({n: cols[n] for n in names if n != "time_s"})
    return pd.DataFrame(data, copy=False)  # one block per column: no 2-D copy (0.4-0.7 s for a long session)
