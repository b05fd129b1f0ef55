"""The Arrow fast path of the text reader (readers.arrow_body) gives exactly what the string
path (readers.textcsv) gives: values, row lines, problems, metadata, errors.

Each file is read twice, once with the fast path off (``read_body`` returning None); the
string path is the reference the other text tests check against values read with ``csv``.
"""
from pathlib import Path

import numpy as np
import pytest
import yaml

from ingest.problems import IngestError
from ingest.profiles import load_profile
from ingest.readers import delimited

DATA = Path(__file__).resolve().parents[1] / "data"
PROFILES = {
    "comma": {"format": "csv", "time": {"source": "t", "unit": "s"}},
    "semicolon_decimal_comma": {"format": "csv", "text": {"delimiter": ";", "decimal": ","},
                                "time": {"source": "t", "unit": "s"}},
    "tab": {"format": "csv", "text": {"delimiter": "\t"}, "time": {"source": "t"}},
    "comment": {"format": "csv", "text": {"comment": "#"}, "time": {"source": "t", "unit": "s"}},
}


def _bodies(d: str, dec: str) -> dict[str, str]:
    rows = [[f"{i * 0.01:.3f}", f"{1.5 + i:.3f}", f"{-2.25 * i:.3f}", str(i)] for i in range(6)]
    rows = [[c.replace(".", dec) for c in r] for r in rows]
    base = [d.join(r) for r in rows]

    def cell(tok):  # row 3, column "a" replaced
        return "\n".join(base[:2] + [d.join([rows[2][0], tok, *rows[2][2:]])] + base[3:]) + "\n"

    out = {"clean": "\n".join(base) + "\n", "no_final_newline": "\n".join(base),
           "truncated_fields": "\n".join(base) + "\n" + d.join(rows[0][:2]),
           "truncated_empty": "\n".join(base) + "\n" + d.join(rows[0][:3] + [""]),
           "blank_lines": "\n".join(base[:2] + ["", ""] + base[2:]) + "\n\n",
           "leading_blank_lines": "\n\n" + "\n".join(base) + "\n",
           "empty_row": "\n".join(base[:2] + [d * 3] + base[2:]) + "\n",
           "trailing_delimiter": "\n".join(b + d for b in base) + "\n",
           "extra_field": "\n".join(base[:3] + [base[3] + d + "9"] + base[4:]) + "\n",
           "short_row": "\n".join(base[:3] + [d.join(rows[3][:2])] + base[4:]) + "\n",
           "quoted": "\n".join(d.join(f'"{c}"' for c in r) for r in rows) + "\n",
           "space_after_delimiter": "\n".join((d + " ").join(r) for r in rows) + "\n",
           "crlf": "\r\n".join(base) + "\r\n",
           "comment_line": "\n".join(base[:2] + ["# note" + d * 3] + base[2:]) + "\n",
           "text_column": "\n".join(d.join(r[:3] + ["on"]) for r in rows) + "\n",
           "time_not_number": "\n".join(base[:2] + [d.join(["x", *rows[2][1:]])] + base[3:]) + "\n",
           "epoch": "\n".join(d.join([f"{1.7e9 + i * 0.01:.3f}".replace(".", dec), *r[1:]])
                              for i, r in enumerate(rows)) + "\n"}
    for tok in ("NA", "nan", "inf", "abc", " 1", "1 ", "", '"a""b"', "1e3", "°C"):
        out[f"cell {tok!r}"] = cell(tok)
    out["cell quoted delimiter"] = cell(f'"a{d}b"')
    return out


CASES = [
    (p, h, b) for p in PROFILES for h in ("plain", "duplicate_names", "non_ascii_names") for b in _bodies(",", ".")
]


@pytest.fixture(scope="module")
def profile_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("profiles")
    for name, doc in PROFILES.items():
        (d / f"{name}.yaml").write_text(yaml.safe_dump({"name": name, **doc}), encoding="utf-8")
    return d


def _case_file(pname, header, case, profile_dir, tmp_path):
    """(path, profile) of one CASES log written with the profile's delimiter and decimal mark."""
    d = PROFILES[pname].get("text", {}).get("delimiter", ",")
    dec = PROFILES[pname].get("text", {}).get("decimal", ".")
    names = {"duplicate_names": ["t", "a", "a", "c"], "non_ascii_names": ["t", "Öl °C", "b µs", "c"]}.get(
        header, ["t", "a", "b", "c"])
    path = tmp_path / "log.csv"
    path.write_bytes((d.join(names) + "\n" + _bodies(d, dec)[case]).encode("utf-8"))
    return path, load_profile(pname, profile_dir)


def _read(path, prof, fast: bool, monkeypatch):
    used = []

    def body(*a, **k):
        r = real(*a, **k) if fast else None
        used.append(r is not None)
        return r

    real = delimited.read_body
    monkeypatch.setattr(delimited, "read_body", body)
    try:
        return delimited.read_delimited(path, prof, path.name), any(used)
    except IngestError as exc:
        return exc, any(used)
    finally:
        monkeypatch.setattr(delimited, "read_body", real)


def _assert_same(fast, slow):
    assert type(fast) is type(slow)
    if isinstance(slow, IngestError):
        assert repr(fast.problem) == repr(slow.problem)
        return
    assert [repr(p) for p in fast.problems] == [repr(p) for p in slow.problems]
    assert (fast.time_name, fast.meta, fast.notes, fast.units) == (slow.time_name, slow.meta, slow.notes, slow.units)
    np.testing.assert_array_equal(fast.time, slow.time)
    np.testing.assert_array_equal(fast.rows, slow.rows)
    assert list(fast.columns) == list(slow.columns)
    for c in slow.columns:
        np.testing.assert_array_equal(fast.columns[c], slow.columns[c])


@pytest.mark.parametrize("pname,header,case", CASES)
def test_fast_path_equals_string_path(pname, header, case, profile_dir, tmp_path, monkeypatch):
    path, prof = _case_file(pname, header, case, profile_dir, tmp_path)
    fast, used = _read(path, prof, True, monkeypatch)
    slow, _ = _read(path, prof, False, monkeypatch)
    _assert_same(fast, slow)
    if case in (
        "clean",
        "blank_lines",
        "leading_blank_lines",
        "empty_row",
        "trailing_delimiter",
        "quoted",
        "text_column",
        "epoch",
        "cell 'NA'",
        "cell 'abc'",
        "crlf",
    ):
        assert used, "a clean block should take the fast path"
    if case in ("extra_field", "short_row", "space_after_delimiter") or (case == "comment_line" and
                                                                                  pname == "comment"):
        assert not used, "this block needs the string path"


@pytest.mark.parametrize("path,profile", [
    (DATA / "real" / "aim_sfj_fuji" / "sfj_fuji_0101_excerpt.csv", "aim_csv"),
    (DATA / "real" / "aim_rs3_fuji_sfj" / "fuji_sfj_0101_excerpt.csv", "aim_csv"),
    (DATA / "real_mimic" / "motec_i2_beacons" / "session.csv", "motec_i2_csv"),
    (DATA / "real_mimic" / "racechrono_v3" / "session_skidpad.csv", "racechrono_v3_csv"),
])
def test_fast_path_on_logger_exports(path, profile, monkeypatch):
    prof = load_profile(profile)
    fast, used = _read(path, prof, True, monkeypatch)
    slow, _ = _read(path, prof, False, monkeypatch)
    assert used
    _assert_same(fast, slow)
