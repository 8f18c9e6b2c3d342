# The run layer's formation-error test: two FCT robots at rest on the floor, robot2 off its slot by
# (0.03, 0.04) m, while the plan rotates the formation by 90 degrees over [2, 4) s and a wall at
# 2.45 m from the room's centre that robot3, rolling outwards at 0.2 m/s, reaches at 2.25 s.
name: formation-metrics
duration_s: 5
seed: 3
environment: {kind: uniform, wall_radius_m: 2.45}
timing: {mode: lockstep, timing: global, rti_rate_hz: 100}
spacecraft:
  - name: robot1
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial: {position_m: [1, 0, 0]}
  - name: robot2
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial: {position_m: [-0.97, 0.04, 0]}
  - name: robot3
    vehicle: ../../../../vehicles/fct_robot.yaml
    initial: {position_m: [0, -2, 0], velocity_m_s: [0, -0.2, 0]}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 1
  slots: {robot1: [1, 0, 0], robot2: [-1, 0, 0], robot3: [0, -2, 0]}
  manoeuvres:
    - {kind: rotate, at_s: 2, duration_s: 2, angle_deg: 90}
telemetry: {rate_hz: 100, formation_rate_hz: 10}
