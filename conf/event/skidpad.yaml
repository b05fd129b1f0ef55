# FSAE skidpad: one timed circle at steady state (flying), the driven line of the rule geometry.
name: skidpad
kind: lap
default_track: skidpad
laps: 1
standing_start: false
