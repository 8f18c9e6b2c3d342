# JPL Formation Control Testbed (FCT) robot.
#
# Published (../shared/reference/parameters.md: JPL testbed pages, FCT design paper abstract, IEEE
# Aerospace 2004, the FAST paper): a translation platform floating on three air-bearing feet over a
# flat floor, carrying an attitude platform on a spherical air bearing (3 rotations); a powered
# vertical stage (6th degree of freedom, active); 16 cold-gas (compressed-air) thrusters for
# translation and attitude; 3 reaction wheels; gyroscopes; a celestial (star) sensor; about 30
# minutes of air. Nothing else is published: every mass, inertia, dimension, thrust, valve time,
# wheel figure, sensor noise and rate below is assumed, marked `# assumed: why`.
#
# Frames: z up. The floor plane is z = 0 of the inertial frame. The translation stage's body frame
# sits on the floor at the robot's centre; the attitude platform's body frame is at the centre of
# the spherical bearing, 1.0 m above the floor with the vertical stage at q = 0.
#
# Totals at q = 0 (the parts below add up to these; scenario_test checks them against the model):
#   translation stage 218 kg, vertical stage 35 kg, attitude platform 167.45 kg: 420.45 kg in all;
#   attitude platform centre of mass at the bearing centre (balanced by its trim ring).
#
# Joint coordinates: floor (planar) = [x, y, yaw of the translation stage] on the floor;
# lift (slider) = height of the vertical stage, prescribed (held by its actuator unless the
# executive drives it); bearing (spherical) = [roll, pitch, yaw] of the attitude platform,
# R = Rx(roll) Ry(pitch) Rz(yaw) relative to the stage (the bearing tilts far less than 90 deg).
vehicle: fct_robot
description: JPL FCT robot (translation stage on air feet, vertical stage, attitude platform on a spherical air bearing)

bodies:
  - name: translation_stage
    parent: ground
    joint: {name: floor, type: planar}   # x, y, yaw on the floor; the floor carries its weight
    parts:
      - {name: chassis_and_air_feet, mass_kg: 140, com_m: [0, 0, 0.20], box_m: [1.2, 1.2, 0.25]}  # assumed: aluminium frame, three air-bearing pucks, ~1.2 m footprint
      - {name: air_tank_port, mass_kg: 14, com_m: [0, 0.35, 0.45], cylinder: {radius_m: 0.10, length_m: 0.60, axis: x}}  # assumed: 9 L carbon tank at 300 bar, full (about 3 kg of air)
      - {name: air_tank_starboard, mass_kg: 14, com_m: [0, -0.35, 0.45], cylinder: {radius_m: 0.10, length_m: 0.60, axis: x}}  # assumed: as the port tank
      - {name: batteries, mass_kg: 35, com_m: [-0.30, 0, 0.45], box_m: [0.40, 0.30, 0.20]}  # assumed: lead-acid/Li packs for ~1 h of operation
      - {name: power_radio_valves, mass_kg: 15, com_m: [0.30, 0, 0.42], box_m: [0.30, 0.30, 0.15]}  # assumed: power electronics, 802.11g radio, regulator manifold

  - name: vertical_stage
    parent: translation_stage
    joint:
      name: lift
      type: slider              # along the stage's z (up)
      parent_frame: {position_m: [0, 0, 0.60]}   # assumed: column base 0.6 m above the floor
      prescribed: true          # powered stage: holds its height (zero acceleration) unless driven
    parts:
      - {name: carriage_and_actuator, mass_kg: 35, com_m: [0, 0, 0.15], box_m: [0.40, 0.40, 0.30]}  # assumed: lift carriage, ball screw and motor

  - name: attitude_platform
    parent: vertical_stage
    joint: {name: bearing, type: spherical, parent_node: bearing_seat}
    parts:
      - {name: deck_and_arms, mass_kg: 90, com_m: [0, 0, 0.12], box_m: [1.10, 1.10, 0.06]}  # assumed: honeycomb deck with four thruster arms
      - {name: reaction_wheel_housing, mass_kg: 15, com_m: [0, 0, 0.25], box_m: [0.35, 0.35, 0.20]}  # assumed: three wheels of 5 kg (their spin inertia is in the devices)
      - {name: thruster_modules, mass_kg: 8, com_m: [0, 0, 0], box_m: [1.10, 1.10, 0.05]}  # assumed: 4 arms x 4 valves, 2 kg per arm, in the bearing-centre plane
      - {name: gyro_package, mass_kg: 2, com_m: [0, 0, 0.36], box_m: [0.15, 0.15, 0.10]}  # assumed: fibre-optic gyro triad
      - {name: flight_computer, mass_kg: 12, com_m: [0, 0, 0.45], box_m: [0.30, 0.25, 0.15]}  # assumed: PowerPC 750 / VxWorks computer, radio, batteries
      - {name: celestial_sensor, mass_kg: 3, com_m: [0, 0, 0.60], box_m: [0.15, 0.15, 0.20]}  # assumed: camera on a mast, looking up at the ceiling "stars"
      # Balances the platform about the bearing centre (sum of mass * z above it is 22.47 kg m),
      # as the FCT's trim masses do, so gravity gives no torque at any attitude.
      - {name: trim_ring, mass_kg: 37.45, com_m: [0, 0, -0.60], cylinder: {radius_m: 0.35, length_m: 0.05, axis: z}}  # assumed: steel ring below the bearing

nodes:
  - {name: bearing_seat, body: vertical_stage, position_m: [0, 0, 0.40]}  # assumed: bearing centre 1.0 m above the floor
  # Thruster arms in the plane of the bearing centre, 0.55 m out (assumed), so horizontal thrust
  # gives no roll or pitch torque.
  - {name: arm_px, body: attitude_platform, position_m: [0.55, 0, 0]}
  - {name: arm_py, body: attitude_platform, position_m: [0, 0.55, 0]}
  - {name: arm_mx, body: attitude_platform, position_m: [-0.55, 0, 0]}
  - {name: arm_my, body: attitude_platform, position_m: [0, -0.55, 0]}
  - {name: wheels, body: attitude_platform, position_m: [0, 0, 0.25]}
  - {name: imu, body: attitude_platform, position_m: [0, 0, 0.36]}
  - {name: celestial_sensor, body: attitude_platform, position_m: [0, 0, 0.60]}  # boresight (node +z) up
  - {name: relative_sensor, body: attitude_platform, position_m: [0, 0, 0.50]}

# Thrusters: at each arm two tangential (opposite senses) and two vertical (up, down). A pair on
# opposite arms firing the same way gives a pure force (moments cancel); firing opposite ways a
# pure yaw torque; vertical pairs give roll and pitch torques. Common values, all assumed:
#   thrust_N 2.0       # assumed: ~2 N air thrusters at regulated pressure; 2 N / 420 kg = 4.8 mm/s^2
#   isp_s 50           # assumed: air exhausting into 1 atm (67 s ideal in vacuum)
#   delays 8 / 12 ms   # assumed: solenoid valve opening / closing
#   minimum impulse 0.02 N s   # assumed: 10 ms pulse
#   propellant_kg 0.367 per thruster: the tank split 16 ways (the device model has one tank per
#     thruster); 30 min at a nominal 5 % duty per thruster = 2 N * 0.05 * 1800 s / (50 s * 9.80665)
#     = 0.367 kg, 5.9 kg of air in all (the two 9 L tanks at 300 bar hold about 6 kg). The air the
#     bearings use is not modelled.
devices:
  - {name: t01, kind: thruster, node: arm_px, direction: [0, 1, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t02, kind: thruster, node: arm_px, direction: [0, -1, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t03, kind: thruster, node: arm_px, direction: [0, 0, 1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t04, kind: thruster, node: arm_px, direction: [0, 0, -1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t05, kind: thruster, node: arm_py, direction: [-1, 0, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t06, kind: thruster, node: arm_py, direction: [1, 0, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t07, kind: thruster, node: arm_py, direction: [0, 0, 1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t08, kind: thruster, node: arm_py, direction: [0, 0, -1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t09, kind: thruster, node: arm_mx, direction: [0, -1, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t10, kind: thruster, node: arm_mx, direction: [0, 1, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t11, kind: thruster, node: arm_mx, direction: [0, 0, 1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t12, kind: thruster, node: arm_mx, direction: [0, 0, -1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t13, kind: thruster, node: arm_my, direction: [1, 0, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t14, kind: thruster, node: arm_my, direction: [-1, 0, 0], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t15, kind: thruster, node: arm_my, direction: [0, 0, 1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}
  - {name: t16, kind: thruster, node: arm_my, direction: [0, 0, -1], thrust_N: 2.0, isp_s: 50, opening_delay_s: 0.008, closing_delay_s: 0.012, minimum_impulse_bit_N_s: 0.02, propellant_kg: 0.367, rate_hz: 10}

  # Reaction wheels, one per platform axis, all values assumed: small wheels of J = 0.02 kg m^2
  # (5 kg, 0.1 m radius rim) at up to 6000 rpm (12.6 N m s) with 0.1 N m motors, enough to slew a
  # ~35 kg m^2 platform at a few deg/s.
  - {name: rw_x, kind: reaction_wheel, node: wheels, spin_axis: [1, 0, 0], inertia_kg_m2: 0.02, max_torque_N_m: 0.1, max_speed_rad_s: 628, viscous_friction_N_m_s: 1.0e-5, coulomb_friction_N_m: 0.002, rate_hz: 100}
  - {name: rw_y, kind: reaction_wheel, node: wheels, spin_axis: [0, 1, 0], inertia_kg_m2: 0.02, max_torque_N_m: 0.1, max_speed_rad_s: 628, viscous_friction_N_m_s: 1.0e-5, coulomb_friction_N_m: 0.002, rate_hz: 100}
  - {name: rw_z, kind: reaction_wheel, node: wheels, spin_axis: [0, 0, 1], inertia_kg_m2: 0.02, max_torque_N_m: 0.1, max_speed_rad_s: 628, viscous_friction_N_m_s: 1.0e-5, coulomb_friction_N_m: 0.002, rate_hz: 100}

  # Gyro triad, assumed to be a tactical fibre-optic class (KVH DSP-3000-like figures).
  - name: gyro
    kind: gyro
    node: imu
    rate_hz: 100                          # assumed: the attitude loop's rate
    bias_deg_per_h: [0.5, -0.3, 0.2]      # assumed: residual after calibration
    noise:
      arw_deg_per_rth: 0.0667             # assumed: 4 deg/h/sqrt(Hz)
      bias_instability_deg_per_h: 1.0     # assumed
      bias_correlation_time_s: 300        # assumed
      rrw_deg_per_h_rth: 0.5              # assumed
    scale_factor_ppm: [100, 100, 100]     # assumed
    resolution_rad_s: 1.0e-7              # assumed
    range_rad_s: 6.98                     # assumed: +-400 deg/s

  # Celestial sensor: a camera looking up at a pseudo-star field, reported as an attitude
  # quaternion (star tracker model). Noise assumed: 10 arcsec across, 40 arcsec about the boresight
  # (a narrow-field camera is weakest in roll), 10 Hz.
  - name: celestial_sensor
    kind: star_tracker
    node: celestial_sensor
    rate_hz: 10                            # assumed
    cross_boresight_noise_arcsec: 10       # assumed
    about_boresight_noise_arcsec: 40       # assumed
    bias_arcsec: [0, 0, 0]

  # Relative sensor (each robot has one): range and bearing to another robot, all round.
  # Off here; a scenario enables it and names its target (devices.relative_sensor.target_spacecraft,
  # target_node).
  - name: relative_sensor
    kind: relative_sensor
    node: relative_sensor
    enabled: false
    rate_hz: 10                  # assumed
    target_node: relative_sensor
    range_noise_m: 0.005         # assumed: 5 mm (a room-scale optical/RF ranging sensor)
    bearing_noise_rad: 0.001     # assumed: 1 mrad
    fov_half_angle_deg: 180      # assumed: all round
    max_range_m: 15              # assumed: beyond the 12.19 m room

  # Room position sensor: the robot's position over the floor, as the FCT's overhead metrology
  # would give it (not published; assumed: a ceiling beacon 3 m above the room's centre ranged and
  # bearing-measured from the attitude platform, 2 mm range and 0.3 mrad bearing noise, 10 Hz).
  # Flight software gets its room position as beacon - R_WN * position.
  - name: room_sensor
    kind: relative_sensor
    node: relative_sensor
    rate_hz: 10                  # assumed
    fixed_target: true
    target_point_m: [0, 0, 3.0]  # assumed: beacon at the ceiling above the room's centre
    range_noise_m: 0.002         # assumed
    bearing_noise_rad: 0.0003    # assumed
    fov_half_angle_deg: 180
    max_range_m: 15
