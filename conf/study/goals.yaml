# The guide's five goals. Requirements come from riding the traction limit with the 80 kW
# mechanical cap (guide, "Accel @ 80 kW Plots") at the study vehicle's mass; the gear reduction
# uses the study vehicle's motors; the sweeps run the study vehicle through the event.
name: goals
requirements_vehicle: traction_limit_80kw
torque_curve_points: 60
aero:
  c_df: [0.0, 1.0, 2.0, 3.0, 4.0]
  c_d: [0.6, 0.9, 1.2, 1.5, 1.8]
chassis:
  cg_height_m: [0.20, 0.225, 0.25, 0.275, 0.30]
  swd: [0.45, 0.50, 0.55, 0.60, 0.65]
power_limit_w: [30000, 40000, 50000, 60000, 70000, 80000]
