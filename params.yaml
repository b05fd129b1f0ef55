# Test days the pipeline processes: one folder data/raw/<name>/ each (with its testday.yaml).
# After a test day, drop its folder in data/raw/ and add its name here, then `dvc repro`.
testdays:
  - demo
