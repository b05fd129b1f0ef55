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
