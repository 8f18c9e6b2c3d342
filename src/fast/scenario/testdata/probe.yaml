# A test vehicle: a bus on a free joint with a body on every other joint type, two flexible bodies
# (modes given as a list and as matrices) and one device of every stock kind.
vehicle: probe
description: every joint type, flexible bodies, every device kind
bodies:
  - name: bus
    mass_kg: 100
    com_m: [0, 0, 0.1]
    inertia_kg_m2: [10, 12, 14]
    joint: {type: free}
  - name: boom
    parent: bus
    mass_kg: 2
    inertia_kg_m2: [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.05]]
    joint: {name: boom_hinge, type: pin, parent_node: hinge, body_frame: {position_m: [-0.5, 0, 0]}}
  - name: carriage
    parent: bus
    mass_kg: 1
    inertia_kg_m2: [0.01, 0.01, 0.01]
    joint: {type: slider, parent_frame: {position_m: [0, 0.5, 0], euler_deg: [90, 0, 0]}}
  - name: sled
    parent: bus
    mass_kg: 1
    inertia_kg_m2: [0.01, 0.01, 0.01]
    joint: {type: planar, parent_frame: {position_m: [0, -0.5, 0]}}
  - name: mirror
    parent: bus
    mass_kg: 0.5
    inertia_kg_m2: [0.002, 0.002, 0.003]
    joint: {type: gimbal, parent_frame: {position_m: [0, 0, 0.8], quaternion: [1, 0, 0, 0]}}
  - name: proof_mass
    parent: bus
    mass_kg: 0.2
    inertia_kg_m2: [0.001, 0.001, 0.001]
    joint: {type: translation}
  - name: camera
    parent: bus
    mass_kg: 0.5
    inertia_kg_m2: [0.002, 0.002, 0.002]
    joint: {type: spherical, parent_frame: {position_m: [0.3, 0, 0.5]}}
  - name: antenna
    parent: bus
    mass_kg: 1.5
    inertia_kg_m2: [0.05, 0.05, 0.08]
    joint: {type: ball, parent_frame: {position_m: [-0.3, 0, 0.5]}}
  - name: array
    parent: bus
    parts:
      - {name: panel, mass_kg: 8, com_m: [1.5, 0, 0], box_m: [2.0, 1.0, 0.02]}
      - {name: yoke, mass_kg: 1, com_m: [0.25, 0, 0], inertia_kg_m2: [0.001, 0.01, 0.01]}
    joint: {type: pin, parent_frame: {position_m: [0.6, 0, 0], euler_deg: [0, 90, 0]}}
    flex:
      modes:
        - {name: bending, frequency_hz: 0.8, damping_ratio: 0.005, participation: [0, -3.0, 0, 0, 0, 2.0]}
        - {name: torsion, frequency_hz: 2.0, damping_ratio: 0.01, participation: [0.5, 0, 0, 0, 0, 0]}
  - name: shade
    parent: antenna
    mass_kg: 5
    inertia_kg_m2: [2, 2, 4]
    joint: {type: ball, parent_frame: {position_m: [0, 0, 0.2]}}
    flex:
      stiffness: [4.0]
      damping: [0.02]
      modal_mass: [1.0]
      participation: [[0], [0], [0], [0], [0], [1.5]]
nodes:
  - {name: hinge, body: bus, position_m: [0.5, 0, 0.2], euler_deg: [0, 0, 90]}
  - {name: imu, body: bus, position_m: [0.1, 0.2, 0.3]}
  - {name: tracker, body: bus, position_m: [0, 0, 0.6], quaternion: [0.70710678118654757, 0.70710678118654757, 0, 0]}
  - {name: thruster_px, body: bus, position_m: [0.5, 0, 0]}
  - {name: wheel, body: bus}
  - {name: ranging, body: bus, position_m: [0, 0, 0.5]}
  - name: array_tip
    body: array
    position_m: [2.5, 0, 0]
    translation_shapes: [[0, 0, 0.4], [0, 0, 0]]
    rotation_shapes: [[0, -0.2, 0], [0.3, 0, 0]]
devices:
  - name: gyro
    kind: gyro
    node: imu
    rate_hz: 100
    bias_deg_per_h: [1, 2, 3]
    noise: {arw_deg_per_rth: 0.01, bias_instability_deg_per_h: 0.1, bias_correlation_time_s: 200, rrw_deg_per_h_rth: 0.01}
    scale_factor_ppm: [10, 20, 30]
    misalignment_rad: [[0, 1.0e-4, 0], [0, 0, 0], [0, 0, 0]]
    resolution_rad_s: 1.0e-6
    range_rad_s: 5
  - name: accel
    kind: accelerometer
    node: imu
    rate_divider: 4
    rate_phase: 1
    bias_m_s2: [1.0e-4, 0, 0]
    noise: {vrw_m_s2_per_rhz: 1.0e-5, bias_instability_m_s2: 1.0e-6, bias_correlation_time_s: 50, arw_m_s3_per_rhz: 1.0e-7}
    range_m_s2: 50
  - name: imu
    kind: imu
    node: imu
    rate_hz: 200
    gyro: {noise: {arw_deg_per_rth: 0.05}}
    accelerometer: {noise: {vrw_m_s2_per_rhz: 2.0e-5}, resolution_m_s2: 1.0e-6}
  - name: tracker
    kind: star_tracker
    node: tracker
    rate_hz: 5
    cross_boresight_noise_arcsec: 3
    about_boresight_noise_arcsec: 20
    outages: [{from_s: 10, to_s: 12.5}]
  - name: ranging
    kind: relative_sensor
    node: ranging
    enabled: false
    rate_hz: 10
    target_node: ranging
    range_noise_m: 0.01
    fov_half_angle_deg: 60
  - name: metrology
    kind: optical_metrology
    node: ranging
    enabled: false
    target_node: ranging
    noise_nm: 5
  - name: wheel
    kind: reaction_wheel
    node: wheel
    spin_axis: [0, 0, 1]
    inertia_kg_m2: 0.05
    max_torque_N_m: 0.2
    max_speed_rad_s: 600
    initial_speed_rad_s: 100
  - name: thruster
    kind: thruster
    node: thruster_px
    direction: [-1, 0, 0]
    thrust_N: 1
    isp_s: 220
    misalignment_rad: [0.001, 0, 0]
    minimum_impulse_bit_N_s: 0.01
    propellant_kg: 2
