# A vehicle for tests/scenarios/broken/vehicle_file_syntax_error.yaml, broken in one way: the
# inertia list is not closed (line 7).
vehicle: unclosed_bracket
bodies:
  - name: bus
    mass_kg: 150
    inertia_kg_m2: [40, 50, 60
nodes:
  - {name: imu, body: bus}
devices:
  - {name: gyro, kind: gyro, node: imu, device_id: 8, rate_hz: 100}
