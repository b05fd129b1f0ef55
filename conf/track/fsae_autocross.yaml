# Hydra config group "track": selects the bundled track data/tracks/fsae_autocross (lapcal-sim track=fsae_autocross)
name: fsae_autocross
ds_m: 0.5
