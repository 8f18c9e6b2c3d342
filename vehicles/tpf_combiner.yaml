# TPF-I combiner spacecraft (Terrestrial Planet Finder Interferometer, 2007 baseline).
#
# Published (../shared/reference/parameters.md, TPF-I Science Working Group report 2007): the
# combiner receives the four collectors' beams in a single hop; 3-axis zero-net-momentum control;
# star trackers + inertial reference unit; 4 reaction wheels + 16 RCS thrusters; S-band
# formation-acquisition sensors (4 pi sr, better than 50 cm and 1 deg). The SWG lists those for the
# collector; the combiner is assumed to carry the same bus equipment. Everything else is assumed,
# marked `# assumed: why`.
#
# Frames: body z along the starlight; the sunshade is on the -z side; beam ports on +x and -x face
# the collectors on either side (the collectors' optical metrology targets them).
vehicle: tpf_combiner
description: TPF-I beam combiner (flexible sunshade), 2007 baseline with assumed values

bodies:
  - name: bus
    joint: {type: free}
    parts:
      - {name: bus_structure_and_avionics, mass_kg: 600, com_m: [0, 0, 0], box_m: [2.6, 2.6, 1.4]}  # assumed: larger bus than a collector's
      - {name: beam_combiner_bench, mass_kg: 500, com_m: [0, 0, 1.0], box_m: [2.4, 2.4, 0.6]}  # assumed: combiner optics, delay lines, cryocooled detector
      - {name: propellant, mass_kg: 150, com_m: [0, 0, -0.2], cylinder: {radius_m: 0.5, length_m: 0.6, axis: z}}  # assumed: as a collector's
      - {name: reaction_wheels, mass_kg: 40, com_m: [0, 0, -0.5], box_m: [0.8, 0.8, 0.3]}  # assumed
      - {name: rcs, mass_kg: 20, com_m: [0, 0, -0.6], box_m: [2.6, 2.6, 0.1]}  # assumed
  - name: sunshade
    parent: bus
    joint: {name: shade_mount, type: pin, parent_node: shade_mount, prescribed: true}
    parts:
      - {name: membranes_and_booms, mass_kg: 150, com_m: [0, 0, -0.5], box_m: [8.0, 8.0, 0.05]}  # assumed: an 8 m shade
    flex:
      modes:   # assumed, as the collector's (smaller shade: a little stiffer)
        - {name: umbrella, frequency_hz: 0.10, damping_ratio: 0.005, participation: [0, 0, 0, 0, 0, 6.7]}    # assumed: sqrt(0.3 * 150 kg)
        - {name: rock_x, frequency_hz: 0.15, damping_ratio: 0.005, participation: [15.7, 0, 0, 0, 0, 0]}   # assumed: sqrt(0.3 * 838 kg m^2)
        - {name: rock_y, frequency_hz: 0.155, damping_ratio: 0.005, participation: [0, 15.7, 0, 0, 0, 0]}

nodes:
  - {name: shade_mount, body: bus, position_m: [0, 0, -0.8]}
  - {name: iru, body: bus, position_m: [0.3, 0, 0]}
  - {name: star_tracker_a, body: bus, position_m: [1.2, 0.6, 0.7], euler_deg: [-30, 0, 0]}  # assumed
  - {name: star_tracker_b, body: bus, position_m: [1.2, -0.6, 0.7], euler_deg: [30, 0, 0]}
  - {name: wheels, body: bus, position_m: [0, 0, -0.5]}
  - {name: acquisition, body: bus, position_m: [0, 0, 0.8]}
  - {name: beam_port_px, body: bus, position_m: [1.3, 0, 1.0]}   # assumed: where +x collectors' beams enter
  - {name: beam_port_mx, body: bus, position_m: [-1.3, 0, 1.0]}  # assumed: the -x side
  - {name: rcs_pp, body: bus, position_m: [1.3, 1.3, -0.6]}
  - {name: rcs_mp, body: bus, position_m: [-1.3, 1.3, -0.6]}
  - {name: rcs_mm, body: bus, position_m: [-1.3, -1.3, -0.6]}
  - {name: rcs_pm, body: bus, position_m: [1.3, -1.3, -0.6]}
  - name: shade_edge
    body: sunshade
    position_m: [4.0, 0, -0.5]
    translation_shapes: [[0, 0, 0.13], [0, 0, 0], [0, 0, -0.22]]   # assumed
    rotation_shapes: [[0, -0.035, 0], [0.06, 0, 0], [0, 0.06, 0]]

devices:
  - {name: rw1, kind: reaction_wheel, node: wheels, spin_axis: [1, 1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}  # assumed: as the collector's
  - {name: rw2, kind: reaction_wheel, node: wheels, spin_axis: [-1, 1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}
  - {name: rw3, kind: reaction_wheel, node: wheels, spin_axis: [-1, -1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}
  - {name: rw4, kind: reaction_wheel, node: wheels, spin_axis: [1, -1, 1], inertia_kg_m2: 0.08, max_torque_N_m: 0.2, max_speed_rad_s: 628, viscous_friction_N_m_s: 2.0e-5, coulomb_friction_N_m: 0.005, rate_hz: 10}

  # RCS as on the collector (assumed 1 N hydrazine, 150 kg split 16 ways).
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

  - name: iru
    kind: gyro
    node: iru
    rate_hz: 100
    noise: {arw_deg_per_rth: 0.00015, bias_instability_deg_per_h: 0.0005, bias_correlation_time_s: 3600, rrw_deg_per_h_rth: 0.0001}  # assumed: as the collector's
    scale_factor_ppm: [5, 5, 5]     # assumed
  - {name: star_tracker_a, kind: star_tracker, node: star_tracker_a, rate_hz: 10, cross_boresight_noise_arcsec: 1, about_boresight_noise_arcsec: 8}  # assumed
  - {name: star_tracker_b, kind: star_tracker, node: star_tracker_b, rate_hz: 10, cross_boresight_noise_arcsec: 1, about_boresight_noise_arcsec: 8}

  # S-band formation-acquisition sensor (assumed as the collector's). Off: a scenario names its target.
  - {name: acquisition, kind: relative_sensor, node: acquisition, enabled: false, rate_hz: 1, target_node: acquisition, range_noise_m: 0.15, bearing_noise_rad: 0.005, fov_half_angle_deg: 180, max_range_m: 10000}
