# @package _global_
# Two objectives, time and terminal energy, over the software power limit (guide, "Accumulator
# Energy Determination"): Optuna NSGA-II returns the Pareto front in optimization_results.yaml.
#   python -m pipelines.study -m study=optimise_power_limit [event=endurance once registered]
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: nsgaii
# study.metric=points: one objective, expected competition points, maximised (TPE is better
# for one objective: add hydra/sweeper/sampler=tpe); the endurance then runs at the swept limit.
study:
  name: point
  objective: [time_s, energy_terminal_wh]
  metric: null
  points_event_settings: {endurance: {software_limit_w: null}}   # the vehicle's (swept) limit
  points_software_limit_endurance_only: true   # ... in the endurance only: the others at 80 kW
hydra:
  sweeper:
    direction: ${lapcal_direction:${study.metric},[minimize,minimize]}
    study_name: power_limit_${vehicle.name}
    n_trials: 30
    n_jobs: 1
    sampler:
      seed: 0
    params:
      vehicle.power_limit.software_limit_w: interval(30000, 80000)
