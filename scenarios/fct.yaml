# JPL Formation Control Testbed: three FCT robots on the 12.19 m flat floor flying a
# triangle of 1.5 m radius about the room's centre under the formation flight software
# fsw/apps/fct_formation (a thread of the simulation per robot). They start at rest 0.4 m off their
# slots (acquisition, about 60 s; the error statistics start at 120 s), hold the triangle, rotate it
# by 60 deg over [200, 400) s, hold, reconfigure it into a 4 m line over [500, 700) s and hold that
# to the end of the 30 minutes of air. robot1 leads: the plan runs
# on its clock; the followers start each manoeuvre at the SCLK time it commands, its own start
# converted with its round-trip estimate of their clock offsets (paper Section IV.A).
#
# Published (../shared/reference/parameters.md): 3 robots, a 40 ft (12.19 m) room, ~30 min of air,
# 802.11g links, synchronised formation rotations. Not published, assumed here: the plan, the
# clocks (TCXO-class: a few ms and up to 20 ppm), the radio's latency (5 ms +- 0.5 ms), the
# control rate (20 Hz) and the gains (fsw/apps/fct_formation defaults).
name: fct
description: FCT three-robot formation, acquisition, 60 deg rotation and reconfiguration to a line
duration_s: 1800
seed: 2005
environment: {kind: uniform, wall_radius_m: 6.095}   # the floor; the room's wall
# assumed: explicit Euler at the 1 ms tick. The robot's motions are slow (at most 9.5 mm/s^2 of
# thrust, wheels below 630 rad/s, every loop below 1 rad/s), so RK4 gives the same figures (over
# 300 s: formation error RMS 0.610 against 0.618 mm, propellant within 0.5 %) at a third of the
# speed; Euler is what lets the 30 minutes run at 100x real time.
integrator: {method: euler}
timing:
  mode: lockstep
  timing: local                       # every robot ticks on its own SCLK
  rti_rate_hz: 20                     # assumed: the FCT flight software's control rate
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: robot1
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [1.2, 0.25, 0]}             # slot [1.5, 0] + (-0.30, 0.25)
    clock: {offset_ms: 1.5, drift_ppm: 5, jitter_us: 1}     # assumed
    fsw: {program: fct_formation}
  - name: robot2
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-0.4, 1.1, 0]}             # slot [-0.75, 1.299] + (0.35, -0.20)
    clock: {offset_ms: -3, drift_ppm: -20, jitter_us: 1}    # assumed
    fsw: {program: fct_formation}
  - name: robot3
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-1.0, -1.65, 0]}           # slot [-0.75, -1.299] + (-0.25, -0.35)
    clock: {offset_ms: 4.2, drift_ppm: 20, jitter_us: 1}    # assumed
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 5, jitter_ms: 0.5}     # assumed: 802.11g latency
  # No data rate: 802.11g carries at most 54 Mbps (data_rate_bps: 54e6, docs/isc.md), which would
  # move every delivery by its air time and change this scenario's recorded digest.
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 120          # acquisition: formation-error statistics from here
  slots: {robot1: [1.5, 0, 0], robot2: [-0.75, 1.299, 0], robot3: [-0.75, -1.299, 0]}
  manoeuvres:
    - {kind: rotate, at_s: 200, duration_s: 200, angle_deg: 60}
    - {kind: reconfigure, at_s: 500, duration_s: 200,
       slots: {robot1: [2.0, 0, 0], robot2: [0, 0, 0], robot3: [-2.0, 0, 0]}}
