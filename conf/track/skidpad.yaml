# Hydra config group "track": selects the bundled track data/tracks/skidpad (lapcal-sim track=skidpad)
name: skidpad
ds_m: 0.5
