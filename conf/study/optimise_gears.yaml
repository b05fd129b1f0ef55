# @package _global_
# Optuna (TPE) over both gear ratios for the accel event:
#   python -m pipelines.study -m study=optimise_gears [hydra.sweeper.n_trials=60]
# Needs hydra-optuna-sweeper. Same study on a cluster: add hydra/launcher=submitit_slurm
# (hydra-submitit-launcher) or hydra/launcher=ray (hydra-ray-launcher); see docs/studies.md.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe
study:
  name: point
  objective: time_s
  metric: null            # points: maximise competition points (study.metric=points)
hydra:
  sweeper:
    direction: ${lapcal_direction:${study.metric},minimize}
    study_name: gears_${vehicle.name}
    n_trials: 40
    n_jobs: 1
    sampler:
      seed: 0
    params:
      vehicle.rear.gear_ratio: interval(3.0, 6.0)
      vehicle.front.gear_ratio: interval(4.0, 10.0)
