# lapcal-calibrate: `lapcal-calibrate testday=demo calibration.kt.max_current_a=150`
testday: demo
vehicle: null                 # design vehicle (conf/vehicle/<name>); null: testday.yaml's vehicle
processed_root: data/processed
out_root: data/calibrated     # fits, diagnostics -> <out_root>/<testday>/
calibrated_conf_dir: conf/vehicle/calibrated
params_file: null             # the DVC stage passes params.yaml: its `calibration` knobs apply
calibration:                  # keyword arguments per fit (calibration/calibrate.py)
  kt: {}
  current_limit: {}
  transmission_dyno: {}
  transmission_track: {}
  pack: {}
  regen: {}
  motor_losses: {}
  efficiency_map: {}
hydra:
  run:
    dir: ${out_root}/${testday}/.hydra_run
  output_subdir: null
  job:
    chdir: false
