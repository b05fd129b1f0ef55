# Sensitivity report (guide, "Sensitivity Report"): the guide's 19 variables and deltas.
# Each variable: path (dotted vehicle field), delta in display units, unit, scale (SI per display
# unit: SI value = display * scale), guide_delta_ms (the guide's Δ accel time, for comparison).
# T_max maps to the controller current: <axle>.motor.peak_torque_nm sets
# phase_current_limit_a = T_max / Kt (models/studies/parameters.py). Kt is moved at fixed peak
# torque (<axle>.motor.kt_fixed_torque_nm_per_a: the current limit becomes T_max / Kt_new), so
# Kt and T_max are independent variables as in the guide's table and a lower Kt only raises the
# back-EMF speed limit (ke = Kt) and the I^2 R loss. For Kt at fixed phase current (T_max falls
# with Kt) use path <axle>.motor.kt_nm_per_a.
name: sensitivity
metric: time_s            # any metric of the event (energy_terminal_wh, ...)
symmetric: false          # true: also -delta (central difference + curvature column)
only: null                # e.g. [m, mu_long, N_rear]: a subset of the variables below, by name
variables:
  - {name: m, path: mass_kg, delta: -20, unit: kg, scale: 1.0, guide_delta_ms: -45.4}
  - {name: mu_long, path: mu_long, delta: 0.1, unit: "-", scale: 1.0, guide_delta_ms: -18.7}
  - {name: CG_z, path: cg_height_m, delta: -1, unit: cm, scale: 0.01, guide_delta_ms: -6.8}
  - {name: wb, path: wheelbase_m, delta: 10, unit: cm, scale: 0.01, guide_delta_ms: -9.9}
  - {name: swd, path: swd, delta: -5, unit: "%", scale: 0.01, guide_delta_ms: -41.0}
  - {name: r_tire, path: tire_radius_m, delta: 1, unit: cm, scale: 0.01, guide_delta_ms: -35.2}
  - {name: C_df, path: c_df, delta: 0.1, unit: "-", scale: 1.0, guide_delta_ms: -0.5}
  - {name: C_d, path: c_d, delta: -0.1, unit: "-", scale: 1.0, guide_delta_ms: -2.7}
  - {name: A_f, path: frontal_area_m2, delta: -0.1, unit: m^2, scale: 1.0, guide_delta_ms: -1.9}
  - {name: cp, path: cp, delta: -5, unit: "%", scale: 0.01, guide_delta_ms: -2.1}
  - {name: Omega_cell, path: accumulator.cell_resistance_ohm, delta: -5, unit: mOhm, scale: 0.001, guide_delta_ms: -35.8}
  - {name: N_cells_series, path: accumulator.cells_series, delta: 1, unit: cell, scale: 1.0, guide_delta_ms: -50.2}
  - {name: N_cells_parallel, path: accumulator.cells_parallel, delta: 1, unit: cell, scale: 1.0, guide_delta_ms: -6.8}
  - {name: Kt_front, path: front.motor.kt_fixed_torque_nm_per_a, delta: -0.01, unit: Nm/A, scale: 1.0, guide_delta_ms: -6.6}
  - {name: Kt_rear, path: rear.motor.kt_fixed_torque_nm_per_a, delta: -0.02, unit: Nm/A, scale: 1.0, guide_delta_ms: -56.8}
  - {name: T_max_front, path: front.motor.peak_torque_nm, delta: 1, unit: Nm, scale: 1.0, guide_delta_ms: 4.6}
  - {name: T_max_rear, path: rear.motor.peak_torque_nm, delta: 2, unit: Nm, scale: 1.0, guide_delta_ms: -20.7}
  - {name: N_front, path: front.gear_ratio, delta: 0.5, unit: "-", scale: 1.0, guide_delta_ms: 10.6}
  - {name: N_rear, path: rear.gear_ratio, delta: -0.5, unit: "-", scale: 1.0, guide_delta_ms: -61.9}
