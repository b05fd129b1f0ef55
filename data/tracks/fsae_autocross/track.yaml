# lapcal FSAE-style autocross / endurance lap, ~1.0 km, designed by lapcal (not a real event's course).
name: fsae_autocross
format: elements
closed: true
source: >-
  lapcal design, drawn to the FSAE course specifications (see rules below). The straight lengths were
  solved so that the lap closes and is ~1000 m long, then rounded to the millimetre; the loader closes
  the sub-millimetre residual.
licence: CC0-1.0
description: >-
  Counter-clockwise lap on a ~240 m x 255 m lot, designed course width 5.0 m: start/finish straight with
  a 7-cone slalom, a double left, an offset S, a chicane, two hairpins joined by a 37.6 m straight,
  esses and a decreasing-radius final turn. Longest straight 58.0 m, tightest centreline radius 7.0 m
  (hairpins), widest turn 44 m diameter.
rules:
  # FSAE Rules, endurance course specifications, tightened where the issue/Formula Student differ:
  max_straight_hairpins_both_ends_m: 77.0   # straights no longer than 77 m with hairpins at both ends
  max_straight_wide_turns_m: 61.0           # ... no longer than 61 m with wide turns on the ends
  constant_turn_diameter_m: [30.0, 50.0]    # FSAE endurance 30-54 m; issue/FS: <= 50 m
  hairpin_min_outside_diameter_m: 9.0       # hairpins: 9 m minimum outside diameter
  slalom_cone_spacing_m: [9.0, 12.0]        # FSAE endurance 9-15 m, autocross 7.62-12.19 m, FS 7.5-12 m
  min_course_width_m: 4.5                   # FSAE endurance minimum track width
  misc: chicanes, multiple turns and decreasing-radius turns are allowed (the chicane uses R 11 m,
    the decreasing-radius turn ends at R 12 m; both above the hairpin minimum)
design:
  course_width_m: 5.0
  target_length_m: 1000.0
elements:
  - straight: 17.609    # start/finish straight (second part), heading east
  - slalom: {cones: 7, spacing_m: 11.0, offset_m: 1.5, first: left}    # slalom: 7 cones in a line 11.0 m apart, passed 1.5 m off (arcs R = 10.83 m)
  - straight: 17.609    # straight
  - arc: {radius_m: 20.0, angle_deg: 45, direction: left}    # T1a constant left, 40 m diameter
  - straight: 57.863    # straight (between two wide turns: ≤ 61 m)
  - arc: {radius_m: 20.0, angle_deg: 45, direction: left}    # T1b constant left, 40 m diameter
  - straight: 58.0    # straight up the east side
  - arc: {radius_m: 20.0, angle_deg: 60, direction: right}    # offset S: constant right, 40 m diameter
  - straight: 38.597    # straight
  - arc: {radius_m: 20.0, angle_deg: 60, direction: left}    # offset S: constant left, 40 m diameter
  - straight: 58.0    # straight
  - arc: {radius_m: 16.0, angle_deg: 90, direction: left}    # T2 constant left, 32 m diameter
  - straight: 58.0    # straight along the north side
  - arc: {radius_m: 11.0, angle_deg: 40, direction: right}    # chicane (misc.): right 40°, R 11 m
  - arc: {radius_m: 11.0, angle_deg: 80, direction: left}    # chicane: left 80°, R 11 m
  - arc: {radius_m: 11.0, angle_deg: 40, direction: right}    # chicane: right 40°, R 11 m
  - straight: 58.0    # straight
  - arc: {radius_m: 7.0, angle_deg: 180, direction: left}    # hairpin 1 left 180°, centreline R 7 m (outside diameter 19 m on a 5 m wide course)
  - straight: 37.609    # straight between the hairpins
  - arc: {radius_m: 7.0, angle_deg: 180, direction: right}    # hairpin 2 right 180°, centreline R 7 m
  - straight: 58.0    # straight
  - arc: {radius_m: 22.0, angle_deg: 90, direction: left}    # T3 constant left, 44 m diameter
  - straight: 42.752    # straight down the west side
  - arc: {radius_m: 15.0, angle_deg: 60, direction: right}    # esses: right 60°, 30 m diameter
  - straight: 58.0    # straight
  - arc: {radius_m: 16.0, angle_deg: 120, direction: left}    # esses: left 120°, 32 m diameter
  - straight: 12.0    # straight
  - arc: {radius_m: 15.0, angle_deg: 60, direction: right}    # esses: right 60°, 30 m diameter
  - straight: 47.752    # straight
  - arc: {radius_m: 20.0, angle_deg: 45, direction: left}    # decreasing-radius left (misc.): 45° at R 20 m …
  - arc: {radius_m: 12.0, angle_deg: 45, direction: left}    # … then 45° at R 12 m
  - straight: 12.609    # start/finish straight (first part; 12.609 + 17.609 = 30.2 m across the line)
