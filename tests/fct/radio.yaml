# Two FCT robots whose links have a data rate: a slow radio (2400 bps, 34 bytes of framing a
# message, a 256-byte transmit queue) below the flight software's clock-sync bursts, so messages
# wait on the air and the queue drops some. fct_digest_test runs it embedded, on two threads and as
# processes: one digest.
name: fct-radio
duration_s: 60
seed: 6
environment: {kind: uniform, wall_radius_m: 6.095}
timing: {mode: lockstep, timing: local, rti_rate_hz: 20, pps: {enabled: true, period_s: 1}}
integrator: {method: euler}
spacecraft:
  - name: robot1
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [1, 0, 0]}
    fsw: {program: fct_formation}
  - name: robot2
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [-1, 0, 0]}
    clock: {offset_ms: 10, drift_ppm: 20}
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 1, jitter_ms: 0.1, data_rate_bps: 2400, frame_overhead_bytes: 34,
     queue_bytes: 256}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 10
  slots: {robot1: [1, 0, 0], robot2: [-1, 0, 0]}
