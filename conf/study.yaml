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
  - _self_
model: two_track          # point_mass | bicycle | two_track
cache_dir: outputs/study_cache   # per-point results (JSON); null: no cache
progress: true            # tqdm bar for long studies
plots: true
hydra:
  run:
    dir: outputs/study/${study.name}/${vehicle.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/study/${study.name}/${vehicle.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
