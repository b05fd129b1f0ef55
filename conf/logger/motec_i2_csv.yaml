# MoTeC i2 Pro CSV export of the WR-217e dash logger (IMU, GPS, beacon). Units from the file.
name: motec_i2_csv
description: MoTeC i2 CSV export (header block, channel-name row, units row)
format: motec_csv
time: {source: Time}
channels:
  Ground Speed: {name: speed_mps}
  Distance: {name: distance_m}
  G Force Long: {name: accel_long_mps2}
  G Force Lat: {name: accel_lat_mps2}
  Gyro Yaw Velocity: {name: yaw_rate_radps}
  GPS Latitude: {name: gps_lat_deg}
  GPS Longitude: {name: gps_lon_deg}
  Beacon: {name: beacon, unit: count}
  Lap Number: {name: lap, unit: count}
  Throttle Pos: {name: throttle}
  Brake Pres Front: {name: brake_pressure_bar}
