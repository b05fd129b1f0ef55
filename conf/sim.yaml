# lapcal-sim: `lapcal-sim event=accel vehicle=wr217e vehicle.mass_kg=300`
defaults:
  - vehicle: wr217e
  - event: accel
  - track: null            # lap events: default_track of the event unless track=<name>
  - _self_
model: two_track          # point_mass | bicycle | two_track (guide Steps 1-3)
ds_m: 0.5                 # lap events: distance grid [m]
plots: true
hydra:
  run:
    dir: outputs/sim/${event.name}/${vehicle.name}/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
