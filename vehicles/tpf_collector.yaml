# TPF-I collector spacecraft (Terrestrial Planet Finder Interferometer, 2007 baseline).
#
# Published (../shared/reference/parameters.md, TPF-I Science Working Group report 2007): 4 m
# collector telescope; 3-axis zero-net-momentum control; star trackers + inertial reference unit;
# 4 reaction wheels + 16 RCS thrusters; S-band formation-acquisition sensors (4 pi sr, better than
# 50 cm and 1 deg); beams sent to the combiner in a single hop (optical metrology on the path).
# Everything else (masses, inertias, geometry, thrust, noise, modes) is assumed, marked
# `# assumed: why`.
#
# Frames: body z along the starlight (telescope boresight); the sunshade is on the -z side (the
# Sun behind); body +x points at the combiner in the array (the metrology line of sight).
# Joints: bus (free) = [quaternion, position]; shade_mount (pin about the bus z), prescribed:
# locked unless the executive drives it.
vehicle: tpf_collector
description: TPF-I collector (4 m telescope, flexible sunshade), 2007 baseline with assumed values

bodies:
  - name: bus
    joint: {type: free}
    parts:
      - {name: bus_structure_and_avionics, mass_kg: 550, com_m: [0, 0, 0], box_m: [2.2, 2.2, 1.2]}  # assumed: a 1.5 t class flight system
      - {name: telescope, mass_kg: 650, com_m: [0, 0, 1.2], cylinder: {radius_m: 2.0, length_m: 1.0, axis: z}}  # assumed: 4 m lightweight primary (~25 kg/m^2), secondary, metering truss
      - {name: propellant, mass_kg: 150, com_m: [0, 0, -0.2], cylinder: {radius_m: 0.5, length_m: 0.6, axis: z}}  # assumed: hydrazine for a 5-year formation mission
      - {name: reaction_wheels, mass_kg: 40, com_m: [0, 0, -0.4], box_m: [0.8, 0.8, 0.3]}  # assumed: 4 wheels of 10 kg (spin inertia in the devices)
      - {name: rcs, mass_kg: 20, com_m: [0, 0, -0.5], box_m: [2.2, 2.2, 0.1]}  # assumed: 16 thrusters, valves, lines
  - name: sunshade
    parent: bus
    joint: {name: shade_mount, type: pin, parent_node: shade_mount, prescribed: true}
    parts:
      - {name: membranes_and_booms, mass_kg: 180, com_m: [0, 0, -0.5], box_m: [9.0, 9.0, 0.05]}  # assumed: a 9 m multilayer shade with deployable booms
    flex:
      # Mass-normalised modes about the mount (assumed: large deployables of this size sit near
      # 0.1 Hz; effective masses ~30 % of the shade's, 0.5 % damping).
      modes:
        - {name: umbrella, frequency_hz: 0.08, damping_ratio: 0.005, participation: [0, 0, 0, 0, 0, 7.35]}    # assumed: sqrt(0.3 * 180 kg)
        - {name: rock_x, frequency_hz: 0.12, damping_ratio: 0.005, participation: [19.4, 0, 0, 0, 0, 0]}    # assumed: sqrt(0.3 * 1260 kg m^2)
        - {name: rock_y, frequency_hz: 0.125, damping_ratio: 0.005, participation: [0, 19.4, 0, 0, 0, 0]}   # assumed: as rock_x, split in frequency

nodes:
  - {name: shade_mount, body: bus, position_m: [0, 0, -0.7]}
  - {name: iru, body: bus, position_m: [0.3, 0, 0]}
  - {name: star_tracker_a, body: bus, position_m: [1.0, 0.5, 0.6], euler_deg: [-30, 0, 0]}  # assumed: boresights canted 30 deg off the telescope axis
  - {name: star_tracker_b, body: bus, position_m: [1.0, -0.5, 0.6], euler_deg: [30, 0, 0]}
  - {name: wheels, body: bus, position_m: [0, 0, -0.4]}
  - {name: acquisition, body: bus, position_m: [0, 0, 0.7]}
  - {name: metrology, body: bus, position_m: [1.1, 0, 0.3], euler_deg: [0, 90, 0]}  # node +z along body +x: the beam to the combiner
  # RCS clusters at the four lower corners of the bus (assumed).
  - {name: rcs_pp, body: bus, position_m: [1.1, 1.1, -0.5]}
  - {name: rcs_mp, body: bus, position_m: [-1.1, 1.1, -0.5]}
  - {name: rcs_mm, body: bus, position_m: [-1.1, -1.1, -0.5]}
  - {name: rcs_pm, body: bus, position_m: [1.1, -1.1, -0.5]}
  - name: shade_edge
    body: sunshade
    position_m: [4.5, 0, -0.5]
    translation_shapes: [[0, 0, 0.12], [0, 0, 0], [0, 0, -0.2]]   # assumed: per mode, m per unit modal coordinate
    rotation_shapes: [[0, -0.03, 0], [0.05, 0, 0], [0, 0.05, 0]]

devices:
  # Reaction wheels in a cube-corner pyramid about z (the device normalises the axes). Assumed
  # HR16-class: J = 0.08 kg m^2, 0.2 N m, 6000 rpm (50 N m s).
  - {name: rw1, kind: reaction_wheel, node: wheels, spin_axis: [1, 1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}
  - {name: rw2, kind: reaction_wheel, node: wheels, spin_axis: [-1, 1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}
  - {name: rw3, kind: reaction_wheel, node: wheels, spin_axis: [-1, -1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}
  - {name: rw4, kind: reaction_wheel, node: wheels, spin_axis: [1, -1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}

  # RCS: per corner cluster +z, -z and both tangential senses about z. Assumed 1 N hydrazine
  # thrusters (Isp 215 s, 5 / 10 ms valve delays, 5 mN s minimum impulse), the 150 kg of propellant
  # split 16 ways (the device model has one tank per thruster).
  - {name: t01, kind: thruster, node: rcs_pp, direction: [0, 0, 1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t02, kind: thruster, node: rcs_pp, direction: [0, 0, -1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t03, kind: thruster, node: rcs_pp, direction: [-0.70710678, 0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t04, kind: thruster, node: rcs_pp, direction: [0.70710678, -0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t05, kind: thruster, node: rcs_mp, direction: [0, 0, 1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t06, kind: thruster, node: rcs_mp, direction: [0, 0, -1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t07, kind: thruster, node: rcs_mp, direction: [-0.70710678, -0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t08, kind: thruster, node: rcs_mp, direction: [0.70710678, 0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t09, kind: thruster, node: rcs_mm, direction: [0, 0, 1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t10, kind: thruster, node: rcs_mm, direction: [0, 0, -1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t11, kind: thruster, node: rcs_mm, direction: [0.70710678, -0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t12, kind: thruster, node: rcs_mm, direction: [-0.70710678, 0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t13, kind: thruster, node: rcs_pm, direction: [0, 0, 1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t14, kind: thruster, node: rcs_pm, direction: [0, 0, -1], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t15, kind: thruster, node: rcs_pm, direction: [0.70710678, 0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}
  - {name: t16, kind: thruster, node: rcs_pm, direction: [-0.70710678, -0.70710678, 0], thrust_N: 1.0, isp_s: 215, opening_delay_s: 0.005, closing_delay_s: 0.010, minimum_impulse_bit_N_s: 0.005, propellant_kg: 9.375, rate_hz: 10}

  # Inertial reference unit: assumed hemispherical-resonator class (SIRU-like figures).
  - name: iru
    kind: gyro
    node: iru
    rate_hz: 100
    noise: {arw_deg_per_rth: 0.00015, bias_instability_deg_per_h: 0.0005, bias_correlation_time_s: 3600, rrw_deg_per_h_rth: 0.0001}  # assumed
    scale_factor_ppm: [5, 5, 5]     # assumed

  # Two star trackers; assumed 1 arcsec across / 8 arcsec about the boresight at 10 Hz, which
  # meets the 0.1 arcmin attitude knowledge of the observation mode with margin.
  - {name: star_tracker_a, kind: star_tracker, node: star_tracker_a, rate_hz: 10, cross_boresight_noise_arcsec: 1, about_boresight_noise_arcsec: 8}
  - {name: star_tracker_b, kind: star_tracker, node: star_tracker_b, rate_hz: 10, cross_boresight_noise_arcsec: 1, about_boresight_noise_arcsec: 8}

  # S-band formation-acquisition sensor: 4 pi sr, 15 cm and 0.3 deg (1 sigma, so 3 sigma within
  # the published 50 cm and 1 deg), 1 Hz (assumed). Off here: a scenario names its target.
  - {name: acquisition, kind: relative_sensor, node: acquisition, enabled: false, rate_hz: 1, target_node: acquisition, range_noise_m: 0.15, bearing_noise_rad: 0.005, fov_half_angle_deg: 180, max_range_m: 10000}

  # Optical metrology along the beam to the combiner: 1 kHz, 5 nm (assumed: laser metrology of
  # interferometer paths is nm class). Off here: a scenario names the combiner and its port node.
  - {name: metrology, kind: optical_metrology, node: metrology, enabled: false, rate_hz: 1000, target_node: beam_port_px, noise_nm: 5}

  # Beam tracker: the angle tracker (quad cell) on the metrology beam, giving the bearing of the
  # combiner's beam port in the metrology node's axes (+z along the beam); with the metrology's
  # path along the beam it fixes the full relative position (fsw/apps/tpf_formation). Assumed:
  # 1 arcsec (4.85e-6 rad) 1 sigma per axis, 4x better than the observation mode's 0.067 arcmin
  # bearing knowledge, as a quad cell on a nm-class metrology beam can be; a 5 deg half-angle
  # field (the hand-off mode's 10 deg cone); 1 mm range (time of flight; the flight software
  # takes the range from the metrology path); 10 Hz, the control rate. Off here: a scenario names
  # the combiner and its port node.
  - {name: beam_tracker, kind: relative_sensor, node: metrology, enabled: false, rate_hz: 10, target_node: beam_port_px, range_noise_m: 0.001, bearing_noise_rad: 4.85e-6, fov_half_angle_deg: 5, max_range_m: 1000}
