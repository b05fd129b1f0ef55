# FSAE autocross: one lap from a standing start.
name: autocross
kind: lap
default_track: fsae_autocross
laps: 1
standing_start: true
