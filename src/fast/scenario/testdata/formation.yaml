# A small test scenario: two probes and one FCT robot, every section of the schema.
name: test-formation
description: scenario layer test
duration_s: 12.5
seed: 42
environment: {kind: none}
timing:
  mode: lockstep
  timing: local
  tick_ms: 1
  rti_rate_hz: 100
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: alpha
    vehicle: probe.yaml
    initial:
      position_m: [1, 2, 3]
      attitude_euler_deg: [0, 0, 90]
      velocity_m_s: [0.1, 0, 0]
      angular_rate_rad_s: [0, 0, 0.01]
      joints:
        boom_hinge: {q: [0.1], u: [0.01]}
        antenna: {q: [1, 0, 0, 0], u: [0, 0, 0.1]}
    devices:
      ranging: {enabled: true, target_spacecraft: beta, rate_hz: 20}
      metrology: {enabled: true, target_spacecraft: beta, target_node: tracker}
      gyro: {noise: {arw_deg_per_rth: 0.02}}
    clock: {offset_ms: 10, drift_ppm: -80, jitter_us: 5, steps: [{at_s: 5, delta_ms: 2}]}
    fsw:
      program: formation_fsw
      arch: ppc
      rates_hz: {attitude: 100, formation: 1}
      parameters:
        role: leader
        gains: {kp: 0.5, kd: [1, 2]}
        name: "007"
  - name: beta
    vehicle: probe.yaml
    initial: {position_m: [11, 2, 3]}
  - name: robot
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial:
      position_m: [2, 3, 0]
      attitude_euler_deg: [0, 0, 30]
      joints:
        bearing: {q: [0, 0, 0.2]}
isc:
  - {from: alpha, to: all, delay_ms: 5, jitter_ms: 1, light_time: true}
  - from: beta
    to: alpha
    delay_ms: 100
    dropouts: [{from_s: 2, to_s: 3}]
    drop_probability: 0.2
    gilbert_elliott: {p_good_bad: 0.01, p_bad_good: 0.3, loss_bad: 0.9}
    max_bytes: 256
    max_rate_hz: 50
faults:
  - {at_s: 3, spacecraft: alpha, device: gyro, kind: bias_step, value: [1.0e-5, 0, 0], until_s: 6}
  - {at_s: 4, spacecraft: beta, device: thruster, kind: thrust_degraded, factor: 0.6}
  - {at_s: 5, spacecraft: alpha, device: imu, kind: sensor_stuck, triad: accelerometer, value: [0, 0, 9.8]}
  - {at_s: 6, spacecraft: robot, device: t05, kind: thruster_stuck_off}
telemetry: {rate_hz: 50, formation_rate_hz: 10}
