# FSAE acceleration event strip.
name: accel
format: elements
closed: false
source: lapcal, FSAE acceleration event (75 m from standing start to the finish line).
licence: CC0-1.0
description: Straight, flat, 75 m, open track.
elements:
  - straight: 75.0
