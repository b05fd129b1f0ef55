# Software power-limit sweep of the endurance (guide, "Accumulator Energy Determination"): the
# study vehicle drives `distance_km` of `track` (laps = round(distance / lap length), first lap
# from a standing start) at each software limit at the accumulator terminals. Tables:
# power_limit_sweep (time, lap time, energy at the terminals and cells, losses, mean power,
# SOC at the end, pack_runs_out), power_limit_rates (slopes, Wh saved per s lost); figure
# power_limit_sweep.png (lap time and energy vs limit, twin axes). The event group is not used.
name: power_limit_sweep
track: fsae_autocross     # a closed lap under data/tracks/ (or a track file)
ds_m: 0.5                 # distance grid [m]
distance_km: 22.0
laps: null                # null: round(distance_km * 1000 / lap length)
standing_start: true
limits:                   # software limits [W]: start..stop (inclusive) by step, or values_w
  start_w: 30000.0
  stop_w: 80000.0
  step_w: 5000.0
  values_w: null
metric: null              # points: + table power_limit_points (P(finish), endurance, efficiency, total)
                          # and the points-optimal limit in the summary (docs/power-limit-sweep.md)
compare: {high_w: 80000.0, low_w: 40000.0}   # the guide's 80 -> 40 kW: +2.5 % time, -20 % energy
