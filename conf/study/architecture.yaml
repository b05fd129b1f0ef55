# Overall architecture comparison (guide): accel for each car. `vehicle: null` is the study's
# own vehicle (vehicle=..., e.g. a calibrated car); same_mass: set to that vehicle's mass (the
# guide benchmarks a) and b) at the same mass).
name: architecture
reference: WR-217e design     # gap column is relative to this label
metric: time_s            # points: also each car's competition points (conf/study.yaml `points`)
cars:
  - {label: traction limit, vehicle: traction_limit, same_mass: true}
  - {label: traction limit + 80 kW mech, vehicle: traction_limit_80kw, same_mass: true}
  - {label: WR-217e design, vehicle: null, same_mass: false}
  - {label: RWD competitor (UPenn-like), vehicle: competitor_rwd, same_mass: false}
  - {label: combustion car (cCar), vehicle: ccar, same_mass: false}
