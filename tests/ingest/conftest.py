"""Helpers to build small test-day folders and ingest them."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

DATA = Path(__file__).parent / "data"


def dyno_frame(n: int = 200, rate_hz: float = 100.0, kt: float = 0.175, limit_a: float = 200.0,
               seed: int = 0) -> pd.DataFrame:
    """Canonical dyno channels of a small current staircase."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    i_cmd = np.repeat(np.linspace(0, 300, 10), int(np.ceil(n / 10)))[:n]
    i = np.minimum(i_cmd, limit_a)
    return pd.DataFrame({
        "time_s": t, "motor_speed_rpm": 3000 + rng.normal(0, 2, n), "shaft_torque_nm": kt * i + rng.normal(0, 0.05, n),
        "phase_current_a": i, "dc_voltage_v": 118.0 - 0.03 * i, "dc_current_a": 0.5 * i, "torque_cmd_nm": 0.217 * i_cmd,
    })


def write_testday(root: Path, files: list[dict], extra: dict | None = None, testday: str | None = None) -> Path:
    """Write testday.yaml listing ``files`` (each a manifest entry) into ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    doc = {"testday": testday or root.name, "date": "2026-06-14", "venue": "test", "vehicle": "wr217e",
           "files": files}
    doc.update(extra or {})
    (root / "testday.yaml").write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return root


def dyno_entry(path: str, run: str, logger: str = "canonical_csv", **kw) -> dict:
    e = {"file": path, "run": run, "kind": "dyno", "motor": "rear", "corner": "rl", "measured_at": "shaft",
         "logger": logger}
    e.update(kw)
    return e


@pytest.fixture
def outputs(tmp_path):
    """(processed root, catalog path) inside tmp_path."""
    return tmp_path / "processed", tmp_path / "catalog.duckdb"


@pytest.fixture
def fixture_file():
    def copy(name: str, dest: Path) -> Path:
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(DATA / name, dest)
        return dest
    return copy
