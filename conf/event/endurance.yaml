# FSAE endurance: 22 km of laps, the first from a standing start (the driver change is not
# modelled). laps: null -> round(distance_km * 1000 / lap length).
name: endurance
kind: lap
default_track: fsae_autocross
distance_km: 22.0
laps: null
standing_start: true
software_limit_w: 40000.0   # guide: the 40 kW endurance limit (null: the vehicle's own setting)
# the highest software limit [W] at which the pack lasts the event (models/studies/finish_limit.py;
# ~10 more endurance runs, bisection to 250 W): summary.json `finish_limit`
finish_limit: true
