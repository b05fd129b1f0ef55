# Gear-ratio sweeps (guide, "Gear Ratio Optimization"): each axle's ratio over a range, for
# several mu_long, the other axle at its design ratio. 31 ratios x 5 mu per axle.
name: gear_sweep
metric: time_s
flat_tol_points: 1.0      # metric=points: flat range within this many points of the best
flat_tol_ms: 5.0          # "no significant difference": within this of the optimum
mus: [1.0, 1.2, 1.4, 1.6, 1.8]
axles:
  rear: {start: 3.0, stop: 6.0, num: 31}
  front: {start: 4.0, stop: 10.0, num: 31}
