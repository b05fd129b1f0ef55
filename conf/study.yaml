# lapcal-study: `python -m pipelines.study study=<name> vehicle=<name> [overrides]`
#   study: sensitivity | gear_sweep | architecture | awd_vs_rwd | goals | point
#          | power_limit_sweep | pack_sizing (22 km endurance, lap solver)
#          | optimise_gears (Optuna sweeper, run with -m)
# Multirun:  python -m pipelines.study -m hydra/launcher=joblib study=point \
#              vehicle.rear.gear_ratio=4.0,4.5,5.0
#   on Ray:  hydra/launcher=lapcal_ray [hydra.launcher.address=<head>:6379] (docs/studies.md, "Clusters")
#   SLURM:   hydra/launcher=submitit_slurm hydra.launcher.partition=<p> ...
defaults:
  - vehicle: wr217e
  - event: accel
  - study: sensitivity
  - competition: fsae_michigan   # study.metric=points: scoring rules + the field's best (conf/competition/)
  - _self_
model: two_track          # point_mass | bicycle | two_track
cache_dir: outputs/study_cache   # per-point results (JSON); null: no cache
progress: true            # tqdm bar for long studies
# study.metric=points: what a study point scores (models/studies/points_metric.py, docs/studies.md)
points:
  events: [accel, skidpad, autocross, endurance]   # each run with conf/event/<name>.yaml
  event_settings: {}      # per event, over its conf/event file, e.g. {endurance: {software_limit_w: null}}
  energy_sigma: 0.05      # relative 1σ of the endurance energy need against the pack
  capacity_rel_std: auto  # cell-capacity fit's std error / value, in quadrature with energy_sigma;
                          # auto: a calibrated vehicle's own fit (provenance), none for a design car
  soc_margin: 0.0         # P(finish) is of the SOC staying above min_soc + soc_margin
  dnf_points: 0.0         # endurance + efficiency points of a car that does not finish
plots: true
hydra:
  run:
    dir: outputs/study/${study.name}/${vehicle.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/study/${study.name}/${vehicle.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
