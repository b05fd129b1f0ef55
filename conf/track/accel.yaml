# Hydra config group "track": selects the bundled track data/tracks/accel (lapcal-sim track=accel)
name: accel
ds_m: 0.5
