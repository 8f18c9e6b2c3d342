# expect: FILE:26:67: key 'isc[0].queue_bytes': queue_bytes needs a data_rate_bps (without one nothing is on the air or waits)
# Broken in one way: a transmit queue on a link without a data rate (nothing would ever wait in it).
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
  - {from: all, to: all, delay_ms: 50, jitter_ms: 2, queue_bytes: 4096}
faults:
  - {at_s: 0.5, spacecraft: robot1, device: gyro, kind: bias_step, value: [1.0e-4, 0, 0], until_s: 0.8}
telemetry: {rate_hz: 100}
