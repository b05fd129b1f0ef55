# Guide, "Overall Architecture Comparison" a): the WR-217e chassis riding the traction limit to
# 75 m: ideal propulsion on all four wheels, no power limit.
defaults:
  - wr217e
  - _self_
name: traction_limit
front:
  motor: null
rear:
  motor: null
accumulator: null
power_limit:
  mode: none
  split: proportional     # no motors: force is removed where the grip is (guide)
