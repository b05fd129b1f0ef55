# The whole FSAE skidpad run as an open track: entry lane, two right laps, two left laps, exit lane.
name: skidpad_figure8
format: elements
closed: false
source: >-
  lapcal, from the FSAE skidpad rule geometry (circle centres 18.25 m apart, lane centre R = 9.125 m,
  so the two driven circles touch at the crossing point where the timing line is). The car enters
  perpendicular to the line of centres, drives the right circle twice (first lap settles, second is
  timed), then the left circle twice, and leaves. The 15 m entry and exit straights are our choice,
  not a rule dimension (they are not timed).
licence: CC0-1.0
description: Entry 15 m, 2 x right circle, 2 x left circle, exit 15 m; 259.3 m; a figure eight (crosses itself by design).
elements:
  - straight: 15.0
  - arc: {radius_m: 9.125, angle_deg: 720, direction: right}
  - arc: {radius_m: 9.125, angle_deg: 720, direction: left}
  - straight: 15.0
