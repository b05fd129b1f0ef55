# Test days the pipeline processes: one folder data/raw/<name>/ each (with its testday.yaml).
# After a test day, drop its folder in data/raw/ and add its name here, then `dvc repro`.
testdays:
  - demo

# Experiment knobs (`dvc exp run -S calibration.kt.max_current_a=150`): merged over
# conf/calibrate.yaml's `calibration` by the calibrate stage; null = the fit's default.
calibration:
  kt:
    max_current_a: null
    min_current_a: null
  current_limit:
    continuous_s: null
