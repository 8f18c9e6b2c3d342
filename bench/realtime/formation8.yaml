# Eight spacecraft for the distributed real-time benchmark (scripts/bench realtime): the TPF-I-class
# formation of scenarios/formation5.yaml (one combiner, collectors 1-4) with three more collectors
# on a 60 m x 10 m inner rectangle, each with the same sensors, clocks of the same class and the
# same flight software (fsw/apps/tpf_formation). Not a published configuration: a load of eight
# spacecraft processes with their flight-software processes.
name: formation8
description: formation5 with three more collectors (eight spacecraft), for the real-time benchmark
duration_s: 2400
seed: 20070501
environment: {kind: none}
timing:
  mode: lockstep
  timing: local                       # every spacecraft ticks on its own SCLK
  rti_rate_hz: 10                     # assumed: formation control at 10 Hz, far above its 0.005 Hz bandwidth
  pps: {enabled: true, period_s: 1}
spacecraft:
  # The combiner at the array's centre; its clock is the formation's time reference.
  - name: combiner
    vehicle: ../../vehicles/tpf_combiner.yaml
    initial:
      position_m: [0, 0, 0]
      velocity_m_s: [0.0004, -0.0002, 0.0001]            # assumed: residual drift after deployment
      attitude_euler_deg: [0.05, -0.03, 0.2]
      angular_rate_rad_s: [1.0e-5, -1.0e-5, 2.0e-5]
    devices:
      # assumed: wheels biased to +-100 rad/s in the pyramid's null space (zero net momentum)
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
    clock: {offset_ms: 0.2, drift_ppm: 0.5, jitter_us: 1}  # assumed: an OCXO master oscillator
    fsw: {program: tpf_formation}
  # Collectors: imaging baseline 120 m along x, nulling baseline 20 m along y (6:1); each
  # starts off its slot (acquisition) with body +x near its beam line to the combiner.
  - name: collector1
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [60.3, 9.8, 0.1]
      velocity_m_s: [-0.001, 0.0005, 0]
      attitude_euler_deg: [0.1, 0, -170.0]               # beam yaw -170.33 deg
      angular_rate_rad_s: [0, 2.0e-5, -1.0e-5]
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px, rate_hz: 10}  # assumed: sampled at the control rate
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px}
      acquisition: {enabled: true, target_spacecraft: combiner}
      t03: {thrust_scale_error: 0.03}                     # assumed: a 3% strong thruster
    clock: {offset_ms: 3, drift_ppm: -4, jitter_us: 2}   # assumed: TCXO-class clocks (see the note at the end)
    fsw: {program: tpf_formation}
  - name: collector2
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [-59.6, 10.2, -0.2]
      velocity_m_s: [0.0005, 0.001, 0.0003]
      attitude_euler_deg: [0, -0.1, -9.3]                # beam yaw -9.67 deg
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx}
      acquisition: {enabled: true, target_spacecraft: combiner}
    clock: {offset_ms: -5, drift_ppm: -10, jitter_us: 2}
    fsw: {program: tpf_formation}
  - name: collector3
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [-60.2, -10.3, 0.15]
      velocity_m_s: [0, -0.0008, 0]
      attitude_euler_deg: [-0.1, 0.05, 10.0]             # beam yaw +9.67 deg
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx}
      acquisition: {enabled: true, target_spacecraft: combiner}
      t12: {thrust_scale_error: -0.02}                    # assumed: a 2% weak thruster
    clock: {offset_ms: 7, drift_ppm: -6, jitter_us: 2}
    fsw: {program: tpf_formation}
  - name: collector4
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [59.8, -9.7, -0.1]
      velocity_m_s: [0.0008, 0, -0.0004]
      attitude_euler_deg: [0, 0.1, 170.6]                # beam yaw 170.33 deg
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px}
      acquisition: {enabled: true, target_spacecraft: combiner}
    clock: {offset_ms: -2, drift_ppm: -14, jitter_us: 2}
    fsw: {program: tpf_formation}
  - name: collector5
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [30.2, 5.1, 0.1]
      velocity_m_s: [0.0003, -0.0004, 0]
      attitude_euler_deg: [0, 0, -170.2]
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_px}
      acquisition: {enabled: true, target_spacecraft: combiner}
    clock: {offset_ms: 1, drift_ppm: -8, jitter_us: 2}
    fsw: {program: tpf_formation}
  - name: collector6
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [-29.8, 4.8, -0.1]
      velocity_m_s: [0.0003, -0.0004, 0]
      attitude_euler_deg: [0, 0, -9.9]
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx}
      acquisition: {enabled: true, target_spacecraft: combiner}
    clock: {offset_ms: -4, drift_ppm: -12, jitter_us: 2}
    fsw: {program: tpf_formation}
  - name: collector7
    vehicle: ../../vehicles/tpf_collector.yaml
    initial:
      position_m: [-30.1, -5.2, 0.05]
      velocity_m_s: [0.0003, -0.0004, 0]
      attitude_euler_deg: [0, 0, 9.3]
    devices:
      rw1: {initial_speed_rad_s: 100}
      rw2: {initial_speed_rad_s: -100}
      rw3: {initial_speed_rad_s: 100}
      rw4: {initial_speed_rad_s: -100}
      metrology: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx, rate_hz: 10}
      beam_tracker: {enabled: true, target_spacecraft: combiner, target_node: beam_port_mx}
      acquisition: {enabled: true, target_spacecraft: combiner}
    clock: {offset_ms: 2, drift_ppm: -5, jitter_us: 2}
    fsw: {program: tpf_formation}
isc:
  # assumed: the UHF inter-spacecraft link (2 Mbps published) with 50 ms of framing and
  # protocol latency, 2 ms jitter (1 sigma); light time (0.2 us at 60 m) neglected.
  - {from: all, to: all, delay_ms: 50, jitter_ms: 2}
formation:
  leader: combiner
  centre_m: [0, 0, 0]
  settling_s: 300
  slots:
    combiner: [0, 0, 0]
    collector1: [60, 10, 0]
    collector2: [-60, 10, 0]
    collector3: [-60, -10, 0]
    collector4: [60, -10, 0]
    collector5: [30, 5, 0]
    collector6: [-30, 5, 0]
    collector7: [-30, -5, 0]
  manoeuvres:
    - {kind: rotate, at_s: 600, duration_s: 1200, angle_deg: 30}
telemetry: {rate_hz: 1, formation_rate_hz: 10}
