# One robot's flight software on the flight processor (tests/ppc/ppc_scenario_test.cc):
# scenarios/fct.yaml's three robots, shortened to 300 s with one 30 deg rotation, the leader
# (robot1) running fct_formation from the PowerPC build under qemu-ppc, the two followers native
# threads. The leader's clock-sync pings, its manoeuvre command and the followers' replies all pass
# between a big-endian emulated FSW and little-endian native ones through the ISC mailboxes.
name: fct-one-ppc
description: FCT formation with the leader's flight software on PowerPC (qemu-ppc), 300 s
duration_s: 300
seed: 2005
environment: {kind: uniform, wall_radius_m: 6.095}
integrator: {method: euler}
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
    fsw: {program: fct_formation, arch: ppc}
  - name: robot2
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [-0.4, 1.1, 0]}
    clock: {offset_ms: -3, drift_ppm: -20, jitter_us: 1}
    fsw: {program: fct_formation}
  - name: robot3
    vehicle: ../../vehicles/fct_robot.yaml
    initial: {position_m: [-1.0, -1.65, 0]}
    clock: {offset_ms: 4.2, drift_ppm: 20, jitter_us: 1}
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 5, jitter_ms: 0.5}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 120
  slots: {robot1: [1.5, 0, 0], robot2: [-0.75, 1.299, 0], robot3: [-0.75, -1.299, 0]}
  manoeuvres:
    - {kind: rotate, at_s: 150, duration_s: 100, angle_deg: 30}
