# expect: FILE:26:69: key 'isc[0].data_rate_bps': expected a whole number of bits per second in [0, 1e12], got 9600.5
# Broken in one way: a link data rate that is not a whole number of bits per second.
name: broken
duration_s: 1
seed: 11
environment: {kind: uniform}
timing:
  mode: lockstep
  timing: local
  rti_rate_hz: 100
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: robot1
    vehicle: ../../../vehicles/fct_robot.yaml
    initial:
      position_m: [-2, 0, 0]
      joints:
        bearing: {q: [0, 0, 0], u: [0.002, -0.001, 0.01]}
    devices:
      relative_sensor: {enabled: true, target_spacecraft: robot2, rate_hz: 10}
    clock: {offset_ms: 3, drift_ppm: 80, jitter_us: 2}
  - name: robot2
    vehicle: ../../../vehicles/fct_robot.yaml
    initial: {position_m: [2, 0.5, 0]}
isc:
  - {from: all, to: all, delay_ms: 50, jitter_ms: 2, data_rate_bps: 9600.5}
faults:
  - {at_s: 0.5, spacecraft: robot1, device: gyro, kind: bias_step, value: [1.0e-4, 0, 0], until_s: 0.8}
telemetry: {rate_hz: 100}
