# FSAE skidpad, one timed circle of the driven line.
name: skidpad
format: elements
closed: true
source: >-
  lapcal, from the FSAE rule geometry of the skidpad: two pairs of concentric circles in a figure
  eight, centres 18.25 m apart, inner circles 15.25 m diameter, outer 21.25 m, driven in the 3.0 m
  lane between them. Driven line = lane centre: R = 15.25/2 + 3.0/2 = 9.125 m (length 57.33 m).
licence: CC0-1.0
description: >-
  One full right-hand circle of the driven line, R = 9.125 m. The event times one right lap and one
  left lap (each after an untimed settling lap) and scores their average; for a left/right-symmetric
  car both equal the time of this single circle, which is what the steady-state solver needs. The
  whole figure-eight run (entry, 2 right, 2 left, exit) is the open track skidpad_figure8.
design: {inner_diameter_m: 15.25, outer_diameter_m: 21.25, lane_width_m: 3.0, centre_distance_m: 18.25,
         driven_radius_m: 9.125}
elements:
  - arc: {radius_m: 9.125, angle_deg: 360, direction: right}
