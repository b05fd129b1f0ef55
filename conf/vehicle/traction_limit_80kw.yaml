# Guide, "Example Case: WR-217e Architecture" ("Accel @ 80 kW Plots") and comparison b): riding
# the traction limit, then 80 kW mechanical (sum F_x v), force removed where the grip is.
defaults:
  - traction_limit
  - _self_
name: traction_limit_80kw
power_limit:
  mode: mechanical
  limit_w: 80000.0
