# Test profile: CANedge J1939 demo log (tests/ingest/data/canedge), decoded by asammdf with its DBC.
name: canedge_j1939
description: CSS Electronics CANedge J1939 demo log
format: can_log
resample_hz: 10
channels:
  WheelBasedVehicleSpeed: {name: speed_mps}
  EngineSpeed: {name: engine_speed_rpm}
