# Motor dyno DAQ writing MF4 with decoded signals (units from the MF4 channel blocks).
name: dyno_daq_mf4
description: dyno DAQ MF4, decoded signals at their own rates
format: mf4
channels:
  n_motor: {name: motor_speed_rpm}
  M_torque: {name: shaft_torque_nm}
  I_phase_rms: {name: phase_current_a}
  U_dc: {name: dc_voltage_v}
  I_dc: {name: dc_current_a}
  M_cmd: {name: torque_cmd_nm}
  T_winding: {name: motor_temp_c}
