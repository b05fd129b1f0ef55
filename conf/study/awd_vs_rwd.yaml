# AWD vs RWD (guide, "Justifying All-Wheel Drive Architecture"): RWD = the vehicle without front
# drive at its mass; AWD = the vehicle with mass + penalty (front motors, inverters, gearboxes).
name: awd_vs_rwd
metric: time_s
mass_penalties_kg: [0, 5, 10, 15, 20, 30, 40, 60, 80]
break_even: true          # also solve for the penalty at which both tie
