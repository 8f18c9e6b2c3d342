# Wheel momentum dump: one FCT robot holding its slot with two of its wheels spun up past the
# flight software's 350 rad/s threshold (rw_x -380 rad/s, rw_z 400 rad/s). Thruster couples
# (vertical pairs for roll, tangential pairs for yaw) bring both below 100 rad/s at the 0.04 N m
# dump torque in about 150 s while the platform stays level and the robot on its slot.
name: fct-desat
duration_s: 200
seed: 6
environment: {kind: uniform, wall_radius_m: 6.095}
timing: {mode: lockstep, timing: local, rti_rate_hz: 20, pps: {enabled: true, period_s: 1}}
integrator: {method: euler}
spacecraft:
  - name: robot1
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [1, 0, 0]}
    devices: {rw_z: {initial_speed_rad_s: 400}, rw_x: {initial_speed_rad_s: -380}}
    fsw: {program: fct_formation}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 10
  slots: {robot1: [1, 0, 0]}
