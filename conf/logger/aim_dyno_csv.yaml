# AiM Race Studio CSV export of the motor dyno's AiM logger. Units come from the file's units row.
name: aim_dyno_csv
description: AiM Race Studio 3 CSV export, motor dyno channels
format: aim_csv
time: {source: Time}
channels:
  Motor Speed: {name: motor_speed_rpm}
  Torque: {name: shaft_torque_nm}
  Phase Current: {name: phase_current_a}
  DC Voltage: {name: dc_voltage_v}
  DC Current: {name: dc_current_a}
  Torque Request: {name: torque_cmd_nm}
  Motor Temp: {name: motor_temp_c}
