# lapcal pipeline. `dvc repro` reruns what changed; see README "Pipeline".
stages:
  accel:
    foreach: [wr217e, traction_limit, traction_limit_80kw]
    do:
      cmd: lapcal-sim event=accel vehicle=${item} hydra.run.dir=outputs/sim/accel/${item}
      deps:
        - conf/sim.yaml
        - conf/event/accel.yaml
        - conf/vehicle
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
