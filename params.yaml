# Test days the pipeline processes: one folder data/raw/<name>/ each (with its testday.yaml), and
# the vehicle its calibration starts from (conf/vehicle/<name>): the design car, or an earlier
# day's calibrated car (`calibrated/<day>`), so what a day does not observe stays as measured before.
# After a test day, drop its folder in data/raw/, add it here, then `dvc repro`.
testdays:
  demo:
    vehicle: wr217e
  demo_day2:                 # dyno re-test after a controller reflash (conf/demo/demo_day2.yaml)
    vehicle: calibrated/demo

# Experiment knobs (`dvc exp run -S calibration.kt.max_current_a=150`): merged over
# conf/calibrate.yaml's `calibration` by the calibrate stage; null = the fit's default.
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
