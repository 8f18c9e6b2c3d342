# scenarios/fct.yaml with every robot's flight software built for the flight processor:
# fct_formation from the PowerPC build of fsw/ (<build>/fsw/ppc/fsw-ppc, static 32-bit big-endian,
# -mcpu=750) run by `fast run` under qemu-ppc, one emulated process per robot, against the same
# reflective memory. Everything else is fct.yaml's (tests/ppc/ppc_scenario_test.cc checks that the
# two files differ only in `arch`, and that they give the same telemetry_sha256).
#   fast run scenarios/fct-ppc.yaml        (needs gcc-powerpc-linux-gnu and qemu-user: scripts/setup)
name: fct-ppc
description: FCT three-robot formation (fct.yaml) with every robot's flight software on PowerPC under qemu-ppc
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
    fsw: {program: fct_formation, arch: ppc}
  - name: robot2
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-0.4, 1.1, 0]}             # slot [-0.75, 1.299] + (0.35, -0.20)
    clock: {offset_ms: -3, drift_ppm: -20, jitter_us: 1}    # assumed
    fsw: {program: fct_formation, arch: ppc}
  - name: robot3
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-1.0, -1.65, 0]}           # slot [-0.75, -1.299] + (-0.25, -0.35)
    clock: {offset_ms: 4.2, drift_ppm: 20, jitter_us: 1}    # assumed
    fsw: {program: fct_formation, arch: ppc}
isc:
  - {from: all, to: all, delay_ms: 5, jitter_ms: 0.5}     # assumed: 802.11g latency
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
