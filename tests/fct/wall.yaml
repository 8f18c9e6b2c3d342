# Safe mode at the wall: one FCT robot whose plan puts its slot 5.6 m from the room's centre (past
# the flight software's 5.0 m safe radius, short of the 6.095 m wall). It starts at rest 4.8 m out
# and heads for its slot at the acquisition speed; on passing 5.0 m it goes to safe mode (mode 3)
# and stops there.
name: fct-wall
duration_s: 100
seed: 7
environment: {kind: uniform, wall_radius_m: 6.095}
timing: {mode: lockstep, timing: local, rti_rate_hz: 20, pps: {enabled: true, period_s: 1}}
integrator: {method: euler}
spacecraft:
  - name: robot1
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [4.8, 0, 0]}
    fsw: {program: fct_formation}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 10
  slots: {robot1: [5.6, 0, 0]}
