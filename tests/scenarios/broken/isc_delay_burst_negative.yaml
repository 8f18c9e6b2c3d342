# expect: FILE:26:123: key 'isc[0].delay_bursts[0].extra_ms': expected a number >= 0, got -100
# Broken in one way: a link delay burst that takes time off the delay.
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
  - {from: all, to: all, delay_ms: 50, jitter_ms: 2, drop_probability: 0.1, delay_bursts: [{from_s: 2, to_s: 4, extra_ms: -100}]}
faults:
  - {at_s: 0.5, spacecraft: robot1, device: gyro, kind: bias_step, value: [1.0e-4, 0, 0], until_s: 0.8}
telemetry: {rate_hz: 100}
