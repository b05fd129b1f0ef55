# Hydra config group "track": selects the bundled track data/tracks/skidpad_figure8 (lapcal-sim track=skidpad_figure8)
name: skidpad_figure8
ds_m: 0.5
