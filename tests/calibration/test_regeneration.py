"""Regeneration detection: observed, not observed, too little braking."""

from calibration.regeneration import detect_regeneration
from calibration.results import FitStatus
from tests.calibration import synthetic as syn


def test_no_regeneration_observed(car, track):
    r = detect_regeneration(track)
    assert r.status is FitStatus.OK and r.value is False
    assert r.diagnostics["braking_s"] > 20 and r.diagnostics["commanded_s"] > 0
    assert "not delivered" in r.reason


def test_regeneration_observed():
    car = syn.CarTruth(regen=True)
    tr = syn.track_log(car, seed=4, duration_s=60)
    r = detect_regeneration(tr)
    assert r.status is FitStatus.OK and r.value is True
    assert r.diagnostics["max_charge_current_a"] > 10


def test_decel_rule_without_brake_channel(car, track):
    r = detect_regeneration(track.drop(columns="brake_pressure_bar"))
    assert r.status is FitStatus.OK and r.value is False


def test_too_little_braking_not_observed(car, track):
    r = detect_regeneration(track[track["brake_pressure_bar"] == 0])
    assert r.status is FitStatus.NOT_OBSERVED and "braking" in r.reason
    r = detect_regeneration(track.drop(columns="pack_current_a"))
    assert r.status is FitStatus.NOT_OBSERVED


def test_dyno_motoring_only_not_observed(dyno):
    r = detect_regeneration(dyno["rear"]["shaft"])
    assert r.status is FitStatus.NOT_OBSERVED
