# Issue 6's clock-offset test: two FCT robots at rest on their slots, robot2's clock 10 ms ahead
# of robot1's (the leader), ISC 1 ms +- 0.1 ms each way. The leader's round-trip estimate of the
# offset (fsw.status.clock_offset_1) must be within 200 us of the truth from the first sync on.
name: fct-clock-offset
duration_s: 130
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
    clock: {offset_ms: 10}
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 1, jitter_ms: 0.1}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 10
  slots: {robot1: [1, 0, 0], robot2: [-1, 0, 0]}
