# Flight software hosted by the run: rate damping with the wheels on robot1's attitude platform.
name: hosted-rate-damping
duration_s: 3
seed: 5
environment: {kind: uniform}
timing: {mode: lockstep, timing: local, rti_rate_hz: 100}
spacecraft:
  - name: robot1
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial:
      joints:
        bearing: {q: [0, 0, 0], u: [0.004, -0.003, 0.02]}
    clock: {offset_ms: 2, drift_ppm: 30}
    fsw: {program: rate_damping, parameters: {interface: fct_robot, gain: 30}}
  - name: robot2
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial: {position_m: [2, 0, 0]}
