# TPF-I-class formation: one combiner (the leader) and four collectors in a stretched X,
# deep space, each spacecraft with its flexible sunshade, running the formation flight software
# fsw/apps/tpf_formation as a thread of the simulation. The array is held for 600 s (the first
# 300 s are acquisition and settling), then rotated 30 deg about the starlight (+z) over 1200 s,
# then held again. Collectors navigate relative to the combiner with optical metrology (path
# along the beam, 5 nm) and the beam's angle tracker (1 arcsec), falling back on the S-band
# acquisition sensor (15 cm, 0.3 deg); every spacecraft runs the plan on the combiner's clock
# (ISC round trips, fsw/apps/tpf_formation/tpf_formation.c).
#
# Published (../shared/reference/parameters.md): 4 collectors + 1 combiner, a stretched X-array of
# aspect ratio 6:1 in a plane normal to the starlight, beams to the combiner in a single hop;
# separations 20-100 m (observation range envelope 20-80 m); trajectories held to +-1 cm. Values
# not published are marked `# assumed: why`.
name: formation5
description: TPF-I five-spacecraft formation, hold and slow array rotation with optical metrology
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
    vehicle: ../vehicles/tpf_combiner.yaml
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
    vehicle: ../vehicles/tpf_collector.yaml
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
    vehicle: ../vehicles/tpf_collector.yaml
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
    vehicle: ../vehicles/tpf_collector.yaml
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
    vehicle: ../vehicles/tpf_collector.yaml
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
  manoeuvres:
    - {kind: rotate, at_s: 600, duration_s: 1200, angle_deg: 30}
telemetry: {rate_hz: 1, formation_rate_hz: 10}
# Clock drifts: the collectors' clocks run slow (-4 to -14 ppm). Relative sensors (metrology,
# beam tracker, acquisition) ask the board for the combiner at their integrator time (true time as
# the PPS disciplines it), so a clock of either sign keeps every relative sample: with collectors at
# +20 and -20 ppm none of the 50,400 per collector is lost over the 2400 s, none older than the
# 42 ms lockstep window (tests/formation5, summary.json spacecraft[i].relative).
