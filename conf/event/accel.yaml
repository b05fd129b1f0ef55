# FSAE Electric acceleration event: standing start, 75 m.
name: accel
distance_m: 75.0
dt_s: 0.001
max_time_s: 30.0
tol_mps2: 1.0e-6
max_iter: 50
