# A vehicle for tests/scenarios/broken/vehicle_file_error.yaml, broken in one way: 'positon_m' for
# 'position_m' in its node (line 9, column 34).
vehicle: typo_node_position
bodies:
  - name: bus                      # on a free joint to ground (the default)
    mass_kg: 150
    inertia_kg_m2: [40, 50, 60]
nodes:
  - {name: imu, body: bus, positon_m: [0, 0, 0.3]}
devices:
  - {name: gyro, kind: gyro, node: imu, device_id: 8, rate_hz: 100}
