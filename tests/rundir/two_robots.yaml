# The run-directory tests' scenario: two FCT robots coasting (no flight software), telemetry at
# 100 Hz, so a run writes a few hundred kB a simulated minute.
name: rundir
duration_s: 2
seed: 7
environment: {kind: uniform}
timing: {mode: lockstep, timing: local, rti_rate_hz: 100}
spacecraft:
  - name: robot1
    vehicle: ../../vehicles/fct_robot.yaml
    initial:
      position_m: [-2, 0, 0]
      velocity_m_s: [0.01, 0, 0]
      joints:
        bearing: {q: [0, 0, 0], u: [0.002, -0.001, 0.01]}
    clock: {offset_ms: 3, drift_ppm: 80, jitter_us: 2}
  - name: robot2
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [2, 0.5, 0]}
    clock: {drift_ppm: -60}
telemetry: {rate_hz: 100}
