# One event run of the study vehicle; the app returns `objective` (a metric name, or a list for
# multi-objective sweepers) so Hydra sweepers (basic, joblib, Optuna, ...) can optimise over any
# vehicle.* override.
name: point
objective: time_s
metric: null              # points: score the point in competition points (objective becomes points, maximised)
