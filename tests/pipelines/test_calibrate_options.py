"""The calibrate stage's options: Hydra config, then the DVC params knobs (dvc exp run -S)."""

import pytest
from omegaconf import OmegaConf

from pipelines.calibrate import fit_options


def test_params_knobs_override_config_and_nulls_are_ignored(tmp_path):
    cfg = OmegaConf.create({"kt": {"fit_offset": True, "min_current_a": None}, "pack": {}})
    params = tmp_path / "params.yaml"
    params.write_text("calibration:\n  kt:\n    max_current_a: 150\n    min_current_a: null\n"
                      "  current_limit:\n    continuous_s: null\n")
    opts = fit_options(cfg, str(params))
    assert opts["kt"] == {"fit_offset": True, "max_current_a": 150}
    assert opts["current_limit"] == {}
    assert fit_options(cfg, None) == {"kt": {"fit_offset": True}, "pack": {}}


def test_config_knobs_reach_the_fits():
    """`lapcal-calibrate calibration.kt.max_current_a=150` composes (the knob exists, null by
    default) and only set knobs are passed on."""
    from pipelines.config import compose_config
    cfg = compose_config("calibrate", ["calibration.kt.max_current_a=150"])
    opts = fit_options(cfg.calibration, None)
    assert opts["kt"] == {"max_current_a": 150}
    assert all(v == {} for k, v in opts.items() if k != "kt")


def test_bad_params_section_names_the_field(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("calibration:\n  kt: 150\n")
    with pytest.raises(ValueError, match=r"calibration\.kt"):
        fit_options(OmegaConf.create({}), str(params))
