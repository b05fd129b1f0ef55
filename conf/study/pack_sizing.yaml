# Accumulator sizing (guide, "Accumulator Energy Determination"): the smallest pack (fewest
# cells Ns x Np; ties: faster endurance) of the study vehicle's cell that finishes the endurance
# at `software_limit_w` with SOC at the end >= min_soc + soc_margin. Every candidate is simulated
# with its own resistance Ns/Np * R_cell; per Ns, Np comes from the resistance/energy fixed point
# (method: fixed_point) or bisection (method: bisect), and is confirmed by simulating Np - 1.
# Tables: pack_candidates (per Ns), pack_iterations, pack_evaluations; figure pack_sizing.png.
name: pack_sizing
track: fsae_autocross
ds_m: 0.5
distance_km: 22.0
laps: null
standing_start: true
software_limit_w: 40000.0 # the guide's endurance limit
soc_margin: 0.05          # above accumulator.min_soc
series: {start: 24, stop: 36}     # cells in series (inclusive)
parallel: {start: 12, stop: 30}   # cells in parallel (inclusive)
method: fixed_point       # fixed_point | bisect
r_guess_ohm: null         # first pack-resistance guess [ohm]; null: the vehicle's own pack
cell_mass_kg: 0.048       # per cell (18650 class) for the pack mass; null: no mass
mass_follows_pack: false  # true: the car's mass moves with the cell count (cell_mass_kg each)
metric: null              # points: + table pack_points (Np_min-1 .. Np_min+points_extra_parallel per Ns)
points_extra_parallel: 3
points_tol: 0.5           # points_best: the fewest cells within this many points of the most
max_time_s: null          # only packs whose endurance takes <= this [s] may be chosen; null: any
