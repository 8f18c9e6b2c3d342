# The FCT formation of scenarios/fct.yaml on a degraded testbed: the same three robots,
# plan and flight software, with
#   - ISC: 20 % of the messages lost at random on every link, and a 20 s radio outage from 470 s
#     (the 480 s clock-sync burst and the first 5 s of the reconfiguration's command window, which
#     opens 15 s before its start at 500 s, fall in it);
#   - clocks at -80 (the leader), 0 and +80 ppm, 10 to 30 ms apart (the rate estimate matters:
#     robot3 gains 160 ppm on the leader, 3.2 ms per 20 s sync period);
#   - robot2's thruster t01 (one of its +y pair and a yaw couple) down to 60 % thrust from 450 s;
#   - gyro bias steps on robot3 (300 s, during the rotation) and robot1 (600 s, during the
#     reconfiguration).
#   - ISC delay bursts of +100 ms on every link: 183-192 s (the rotation's command window, which
#     opens 15 s before its start at 200 s), 258-263 s (the 260 s clock-sync burst: its round trips
#     take over 200 ms and the flight software's round-trip gate must refuse them), 495-520 s (the
#     reconfiguration's start at 500 s and the 500 s sync, right after the outage) and 1100-1130 s.
name: fct-degraded
description: FCT three-robot formation with ISC losses and an outage, drifting clocks, a weak thruster and gyro bias steps
duration_s: 1800
seed: 2006
environment: {kind: uniform, wall_radius_m: 6.095}
integrator: {method: euler}         # as scenarios/fct.yaml
timing:
  mode: lockstep
  timing: local
  rti_rate_hz: 20
  pps: {enabled: true, period_s: 1}
spacecraft:
  - name: robot1
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [1.2, 0.25, 0]}
    clock: {offset_ms: 10, drift_ppm: -80, jitter_us: 2}
    fsw: {program: fct_formation}
  - name: robot2
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-0.4, 1.1, 0]}
    clock: {offset_ms: -10, drift_ppm: 0, jitter_us: 2}
    fsw: {program: fct_formation}
  - name: robot3
    vehicle: ../vehicles/fct_robot.yaml
    initial: {position_m: [-1.0, -1.65, 0]}
    clock: {offset_ms: 20, drift_ppm: 80, jitter_us: 2}
    fsw: {program: fct_formation}
isc:
  - {from: all, to: all, delay_ms: 5, jitter_ms: 0.5, drop_probability: 0.2,
     dropouts: [{from_s: 470, to_s: 490}],
     delay_bursts: [{from_s: 183, to_s: 192, extra_ms: 100}, {from_s: 258, to_s: 263, extra_ms: 100},
                    {from_s: 495, to_s: 520, extra_ms: 100}, {from_s: 1100, to_s: 1130, extra_ms: 100}]}
faults:
  - {at_s: 450, spacecraft: robot2, device: t01, kind: thrust_degraded, factor: 0.6}
  - {at_s: 300, spacecraft: robot3, device: gyro, kind: bias_step, value: [5.0e-5, -3.0e-5, 8.0e-5]}
  - {at_s: 600, spacecraft: robot1, device: gyro, kind: bias_step, value: [-4.0e-5, 6.0e-5, -5.0e-5]}
telemetry: {rate_hz: 10, formation_rate_hz: 10}
formation:
  leader: robot1
  centre_m: [0, 0, 0]
  settling_s: 120
  slots: {robot1: [1.5, 0, 0], robot2: [-0.75, 1.299, 0], robot3: [-0.75, -1.299, 0]}
  manoeuvres:
    - {kind: rotate, at_s: 200, duration_s: 200, angle_deg: 60}
    - {kind: reconfigure, at_s: 500, duration_s: 200,
       slots: {robot1: [2.0, 0, 0], robot2: [0, 0, 0], robot3: [-2.0, 0, 0]}}
