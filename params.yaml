# Test days the pipeline processes: one folder data/raw/<name>/ each (with its testday.yaml), and
# the vehicle its calibration starts from (conf/vehicle/<name>): the design car, or an earlier
# day's calibrated car (`calibrated/<day>`), so what a day does not observe stays as measured before.
# After a test day, drop its folder in data/raw/, add it here, then `dvc repro`.
# A day's own `calibration` knobs (any of conf/calibrate.yaml's, null = no change) merge over the
# shared block below for that day only, and rerun only that day's calibrate stage, e.g.
#   bench_day: {vehicle: wr217e, calibration: {bench_kt: {eiv_correction: false}}}
testdays:
  demo:
    vehicle: wr217e
  demo_day2:                 # dyno re-test after a controller reflash (conf/demo/demo_day2.yaml)
    vehicle: calibrated/demo
    calibration: {}          # this day's knobs (docs/calibration.md "Knobs")

# Experiment knobs of every day (`dvc exp run -S calibration.kt.max_current_a=150`): merged over
# conf/calibrate.yaml's `calibration` (which lists every knob) by the calibrate stage, under the
# day's own `testdays.<day>.calibration`; null = no change (the fit's default).
calibration:
  kt:
    max_current_a: null
    min_current_a: null
  current_limit:
    continuous_s: null

# Simulation knobs of the simulate stage (`dvc exp run -S simulate.endurance.software_limit_w=35000`,
# `-S simulate.vehicle.mass_kg=290`): Hydra overrides of conf/sim.yaml for both the design and the
# calibrated vehicle (pipelines/simulate.py: sim_overrides); null = the config's own value.
simulate:
  competition: fsae_michigan  # conf/competition/<name>: the reality table's points rows
  model: null              # point_mass | bicycle | two_track
  ds_m: null               # lap events' distance grid [m]
  accel:
    dt_s: null
  autocross:
    track: null            # a bundled track (data/tracks) or conf/track/<name>
  endurance:
    track: null
    distance_km: null
    software_limit_w: null # conf/event/endurance.yaml: 40 kW
  vehicle:                 # any vehicle parameter, nested as in conf/vehicle/*.yaml
    mass_kg: null
