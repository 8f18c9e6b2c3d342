# Two FCT robots under their formation flight software, integrated by CVODE (Adams): the
# checkpoint tests resume it at 2.5, 5 and 7.5 s. CVODE keeps a step history across ticks and
# restarts only where the actuators' inputs change, so some checkpoints fall long after its last
# restart and the resume must rebuild that history exactly.
name: cvode_pair
description: two FCT robots integrated by CVODE, for the checkpoint tests
duration_s: 10
seed: 77
environment: {kind: uniform, wall_radius_m: 6.095}
integrator: {method: cvode, cvode_method: adams, rtol: 1e-9, atol: 1e-11}
timing:
  mode: lockstep
  timing: local
  rti_rate_hz: 20
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: robot1
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [1.2, 0.25, 0]}
    clock: {offset_ms: 1.5, drift_ppm: 5, jitter_us: 1}
    fsw: {program: fct_formation}
  - name: robot2
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [-0.4, 1.1, 0]}
    clock: {offset_ms: -3, drift_ppm: -20, jitter_us: 1}
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 5, jitter_ms: 0.5}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 5
  slots: {robot1: [1.5, 0, 0], robot2: [-0.75, 1.299, 0]}
