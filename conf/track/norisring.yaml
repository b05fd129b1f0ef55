# Hydra config group "track": selects the bundled track data/tracks/norisring (lapcal-sim track=norisring)
name: norisring
ds_m: 0.5
