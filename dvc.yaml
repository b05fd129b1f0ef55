# lapcal pipeline: demo data -> ingest -> calibrate -> simulate -> report, per test day.
# `dvc repro` reruns what changed (configs in conf/ are deps); see README "Pipeline".
stages:
  demo_track:
    cmd: python -m pipelines.demo_track --out outputs/demo/track_channels.parquet
    deps:
      - pipelines/demo_track.py
      - pipelines/demo/truth.py
      - models
      - conf/vehicle/wr217e.yaml
      - data/tracks/fsae_autocross
    outs:
      - outputs/demo/track_channels.parquet

  demo:
    cmd: lapcal-demo --out data/raw/demo --track-channels outputs/demo/track_channels.parquet
    deps:
      - pipelines/demo_testday.py
      - pipelines/demo
      - ingest/writers
      - outputs/demo/track_channels.parquet
    outs:
      - data/raw/demo

  demo_day2:
    # a later demo day: dyno re-test after the controller reflash (no track session)
    cmd: lapcal-demo --day conf/demo/demo_day2.yaml --out data/raw/demo_day2
    deps:
      - pipelines/demo_testday.py
      - pipelines/demo
      - ingest/writers
      - conf/demo/demo_day2.yaml
    outs:
      - data/raw/demo_day2

  ingest:
    # incremental: unchanged runs are skipped and an unchanged day changes no byte of the catalog
    # or of data/processed/<day>/ (its runs and its catalog slice catalog.json), so the stages of
    # the other days stay up to date when a day is added or re-ingested (README "Pipeline")
    cmd: lapcal-ingest --all data/raw --keep-going
    deps:
      - data/raw
      - ingest
      - pipelines/ingest_cli.py
      - conf/logger
      - conf/units.yaml
      - conf/plausibility.yaml
    outs:
      - data/processed:
          persist: true
      - data/catalog.duckdb:
          persist: true

  calibrate:
    foreach: ${testdays}
    do:
      cmd: lapcal-calibrate testday=${key} base_vehicle=${item.vehicle} params_file=params.yaml
      params:
        - calibration       # every day's knobs
        - testdays.${key}   # this day's vehicle and its own calibration knobs
      deps:
        - data/processed/${key}
        - calibration
        - pipelines/calibrate.py
        - pipelines/json_safe.py
        - conf/calibrate.yaml
        - conf/vehicle/wr217e.yaml
        - conf/vehicle/${item.vehicle}.yaml
      outs:
        - data/calibrated/${key}
        - conf/vehicle/calibrated/${key}.yaml:
            cache: false

  simulate:
    foreach: ${testdays}
    do:
      cmd: python -m pipelines.simulate --testday ${key} --out outputs --params params.yaml
      params:
        - simulate
      deps:
        - conf/vehicle/calibrated/${key}.yaml
        - conf/vehicle/${item.vehicle}.yaml
        - conf/sim.yaml
        - conf/event
        - models
        - data/tracks
        - pipelines/sim.py
        - pipelines/simulate.py
        - pipelines/json_safe.py
        - reports/accel_plots.py
        - reports/lap_plots.py
        - reports/reality.py      # the metrics whose uncertainty is propagated
        - reports/points_row.py   # the points scored in every propagation run
        - conf/competition
      outs:
        - outputs/${key}/sim

  report:
    foreach: ${testdays}
    do:
      # the day's own catalog rows (data/processed/<day>/catalog.json), not the whole catalog
      cmd: lapcal-report --testday ${key} --catalog data/processed/${key}/catalog.json
      deps:
        - data/processed/${key}
        - data/calibrated/${key}
        - conf/vehicle/calibrated/${key}.yaml
        - outputs/${key}/sim
        - conf/event
        - reports/reality.py
        - reports/points_row.py
        - conf/competition
        - reports/lost_torque.py
        - reports/lap_band.py
        - reports/lap_energy.py
        - reports/lap_segments.py
        - reports/testday_inputs.py
        - reports/testday_compute.py
        - reports/testday_sections.py
        - reports/testday_report.py
        - calibration/lap_data.py
        - calibration/lap_band.py
        - calibration/lap_band_holdout.py
        - pipelines/report.py
        - models
      outs:
        - reports/${key}/index.html
        - reports/${key}/segments.csv
      metrics:
        - reports/${key}/metrics.json:
            cache: false
      plots:
        - reports/${key}/velocity.csv:
            x: distance_m
            y: mean_mps
            cache: false

  trend:
    # every calibrated test day side by side, and what moved between consecutive days
    cmd: lapcal-trend --calibrated data/calibrated --catalog data/catalog.duckdb --out reports/trend
    deps:
      - data/calibrated
      - data/catalog.duckdb
      - reports/trend.py
      - reports/html.py
      - pipelines/trend.py
    outs:
      - reports/trend/index.html
      - reports/trend/trend.csv:
          cache: false
    metrics:
      - reports/trend/changes.json:
          cache: false

  accel:
    foreach: [wr217e, traction_limit, traction_limit_80kw]
    do:
      cmd: lapcal-sim event=accel vehicle=${item} hydra.run.dir=outputs/sim/accel/${item}
      deps:
        - conf/sim.yaml
        - conf/event/accel.yaml
        - conf/vehicle/wr217e.yaml
        - conf/vehicle/traction_limit.yaml
        - conf/vehicle/traction_limit_80kw.yaml
        - models
        - pipelines/sim.py
        - reports/accel_plots.py
      outs:
        - outputs/sim/accel/${item}/trace.parquet
        - outputs/sim/accel/${item}/accel.png
        - outputs/sim/accel/${item}/mech_power.png
        - outputs/sim/accel/${item}/tire_power.png
        - outputs/sim/accel/${item}/tire_torque.png
        - outputs/sim/accel/${item}/torque_speed.png
      metrics:
        - outputs/sim/accel/${item}/summary.json:
            cache: false

plots:
  # measured mean lap speed, its band and the tuned lap sim of the demo day (`dvc plots show`)
  - demo velocity band:
      x: distance_m
      y:
        reports/demo/velocity.csv: [mean_mps, lower_mps, upper_mps, sim_mps]
