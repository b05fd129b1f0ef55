"""The numba cache folder follows the sources compiled code depends on, and only those."""

import shutil
from pathlib import Path

import models
from models import cache_digest, numba_sources

SRC = Path(models.__file__).resolve().parent


def test_sources_are_the_numba_modules_and_what_they_import():
    rel = {str(p.relative_to(SRC)) for p in numba_sources()}
    # numba modules, and pure-Python modules they import (the parameter tuple, constants)
    assert {"tire.py", "drive.py", "solvers/lap.py", "solvers/accel.py", "kernel.py",
            "params.py", "jit.py"} <= rel
    # pure-Python orchestration nothing compiled imports
    assert not any(r.startswith("studies/") for r in rel)
    assert "events.py" not in rel and "log_channels.py" not in rel


def test_digest_moves_with_a_physics_edit_not_with_a_study_edit(tmp_path):
    tree = tmp_path / "models"
    shutil.copytree(SRC, tree, ignore=shutil.ignore_patterns("__pycache__"))
    before = cache_digest(tree)
    assert before == cache_digest(SRC)
    (tree / "studies" / "sweep.py").write_text((tree / "studies" / "sweep.py").read_text() + "\n# x\n")
    (tree / "events.py").write_text((tree / "events.py").read_text() + "\n# x\n")
    assert cache_digest(tree) == before
    (tree / "tire.py").write_text((tree / "tire.py").read_text() + "\n# x\n")
    after_tire = cache_digest(tree)
    assert after_tire != before
    # a module a numba module imports from counts too
    (tree / "params.py").write_text((tree / "params.py").read_text() + "\n# x\n")
    assert cache_digest(tree) != after_tire
    # a new numba module in the studies joins the set
    (tree / "studies" / "fast.py").write_text("from models.jit import jit\n")
    assert tree / "studies" / "fast.py" in numba_sources(tree)


# --- the cache survives a new checkout path (models/numba_cache.py) -------------------------------

_PROBE = """
import json
from models.forward.road_load import longitudinal_road_load_n as f
value = f(300.0, 1.0, 10.0, 0.0, 1.2, 1.0, 3.0, 0.015)
print(json.dumps({"value": value, "hits": sum(f.stats.cache_hits.values()),
                  "misses": sum(f.stats.cache_misses.values()), "cache_path": f._cache.cache_path}))
"""


def _checkout(dest: Path) -> Path:
    """A copy of the models package in its own folder, as a second clone would have it."""
    shutil.copytree(SRC, dest / "models", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _run_probe(checkout: Path, cache_dir: Path) -> dict:
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(checkout), NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", _PROBE], cwd=checkout, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_checkout_in_another_folder_reuses_the_compiled_code(tmp_path):
    cache = tmp_path / "cache"
    first = _run_probe(_checkout(tmp_path / "clone_a"), cache)
    assert first["misses"] == 1 and first["hits"] == 0  # compiled in the first folder
    second = _run_probe(_checkout(tmp_path / "elsewhere" / "clone_b"), cache)
    assert second["misses"] == 0 and second["hits"] == 1  # loaded, not compiled again
    assert second["value"] == first["value"]
    assert second["cache_path"] == first["cache_path"]
    assert Path(first["cache_path"]).is_relative_to(cache) and "clone_a" not in first["cache_path"]


def test_a_changed_source_a_kernel_inlines_from_recompiles(tmp_path):
    cache = tmp_path / "cache"
    first = _run_probe(_checkout(tmp_path / "clone_a"), cache)
    edited = _checkout(tmp_path / "clone_b")
    # rolling resistance lives in models/road_load.py, inlined into models/forward/road_load.py:
    # numba's own per-file stamp would not see this edit
    rr = edited / "models" / "road_load.py"
    text = rr.read_text()
    assert "return c_rr * fz_total_n" in text
    rr.write_text(text.replace("return c_rr * fz_total_n", "return 2.0 * c_rr * fz_total_n"))
    second = _run_probe(edited, cache)
    assert second["misses"] == 1 and second["hits"] == 0
    fz = 300.0 * 9.80665 + 0.5 * 1.2 * 3.0 * 100.0  # m g + downforce at 10 m/s
    assert abs((second["value"] - first["value"]) - 0.015 * fz) < 1e-6 * abs(first["value"])
    # and the first source still finds its own copy
    again = _run_probe(tmp_path / "clone_a", cache)
    assert again["misses"] == 0 and again["hits"] == 1 and again["value"] == first["value"]


def test_the_warm_up_starts_only_the_solvers_without_index_files(tmp_path):
    from tests.numba_warm import cold_solvers

    assert cold_solvers(tmp_path) == ["accel", "lap"]
    (tmp_path / "models.solvers").mkdir()
    (tmp_path / "models.solvers" / "accel.accel_kernel-70.py311.nbi").write_bytes(b"")
    assert cold_solvers(tmp_path) == ["lap"]
    for fn in ("speed_profile-246", "standing_profile-226"):
        (tmp_path / "models.solvers" / f"lap.{fn}.py311.nbi").write_bytes(b"")
    assert cold_solvers(tmp_path) == ["lap"]  # energy_pass still missing
    (tmp_path / "models.solvers" / "lap.energy_pass-308.py311.nbi").write_bytes(b"")
    assert cold_solvers(tmp_path) == []
