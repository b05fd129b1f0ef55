# WR-217e vehicle CAN bus, raw frames decoded with the car's DBC (given per file in testday.yaml).
# Reads candump .log, Vector .asc/.blf (python-can) and CANedge-style MF4 bus logging (asammdf).
# Keys are DBC signal names; units come from the DBC unless set here.
name: wr217e_can
description: WR-217e CAN bus (inverters, BMS, VCU), raw frames + DBC
format: can_log
resample_hz: 100
channels:
  MotorSpeed_FL: {name: motor_speed_rpm_fl}
  MotorSpeed_FR: {name: motor_speed_rpm_fr}
  MotorSpeed_RL: {name: motor_speed_rpm_rl}
  MotorSpeed_RR: {name: motor_speed_rpm_rr}
  PhaseCurrent_FL: {name: phase_current_a_fl}
  PhaseCurrent_FR: {name: phase_current_a_fr}
  PhaseCurrent_RL: {name: phase_current_a_rl}
  PhaseCurrent_RR: {name: phase_current_a_rr}
  TorqueCmd_FL: {name: torque_cmd_nm_fl}
  TorqueCmd_FR: {name: torque_cmd_nm_fr}
  TorqueCmd_RL: {name: torque_cmd_nm_rl}
  TorqueCmd_RR: {name: torque_cmd_nm_rr}
  PackVoltage: {name: pack_voltage_v}
  PackCurrent: {name: pack_current_a}
  SOC: {name: soc}
  CellTempMax: {name: cell_temp_max_c}
  Throttle: {name: throttle}
  BrakePressureFront: {name: brake_pressure_bar}
