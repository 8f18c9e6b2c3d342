# Reflective-memory interface definition: the register map the flight software
# sees, as on the vehicle's VME-era hardware. One file per vehicle type; fast_rmem_gen makes the
# flight software's C header from it and the simulator reads the same file, so both sides share
# every offset and the layout hash proves it when the block is opened.
#
# Format version 1: the system region 0x000-0x0FF (header, SCLK register block, interrupt and
# acknowledgement counters) is fixed by the version (src/fast/rmem/layout.h); every block below is
# 64-byte aligned, starts with its 32-bit sequence word (bytes 0-7), and lists every field's
# offset within the block, width and type. Every register is big-endian; no padding is left to a
# compiler (bytes not listed are reserved and read as zero).
#
# Sensor blocks: map names the member of the device's sample (count, tick, sclk_ns, or e.g.
# rate_rad_s.x). Command blocks: reaction wheel torque_N_m; thruster mode, seq, pulse_width_s.
interface: tpf
description: TPF-I collector and combiner (vehicles/tpf_collector.yaml, vehicles/tpf_combiner.yaml)
version: 1
byte_order: big
size: 0x6000
mailboxes: {to_fsw: 0x1000, from_fsw: 0x2400, slots: 8, slot_bytes: 512}
# The flight software's critical data store (fsw_hal.h, fsw_cds_*): tpf_formation's state is
# 3.2 kB stored (8 kB: headroom for the program to grow).
cds: {offset: 0x4000, size: 0x2000}
blocks:
  # Inertial reference unit (gyro triad), rad/s.
  - name: iru
    kind: sensor
    device: iru
    offset: 0x0100
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: rate_x, offset: 32, type: f64, map: rate_rad_s.x}
      - {name: rate_y, offset: 40, type: f64, map: rate_rad_s.y}
      - {name: rate_z, offset: 48, type: f64, map: rate_rad_s.z}
  # Star tracker: attitude quaternion [w, x, y, z] of R_WS.
  - name: star_tracker_a
    kind: sensor
    device: star_tracker_a
    offset: 0x0140
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: q_w, offset: 32, type: f64, map: q_WS.w}
      - {name: q_x, offset: 40, type: f64, map: q_WS.x}
      - {name: q_y, offset: 48, type: f64, map: q_WS.y}
      - {name: q_z, offset: 56, type: f64, map: q_WS.z}
  - name: star_tracker_b
    kind: sensor
    device: star_tracker_b
    offset: 0x0180
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: q_w, offset: 32, type: f64, map: q_WS.w}
      - {name: q_x, offset: 40, type: f64, map: q_WS.x}
      - {name: q_y, offset: 48, type: f64, map: q_WS.y}
      - {name: q_z, offset: 56, type: f64, map: q_WS.z}
  # Acquisition sensor (coarse relative sensor; off unless a scenario enables it).
  - name: acquisition
    kind: sensor
    device: acquisition
    optional: true
    offset: 0x01c0
    size: 96
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: range, offset: 32, type: f64, map: range_m}
      - {name: bearing_x, offset: 40, type: f64, map: bearing.x}
      - {name: bearing_y, offset: 48, type: f64, map: bearing.y}
      - {name: bearing_z, offset: 56, type: f64, map: bearing.z}
      - {name: position_x, offset: 64, type: f64, map: position_m.x}
      - {name: position_y, offset: 72, type: f64, map: position_m.y}
      - {name: position_z, offset: 80, type: f64, map: position_m.z}
  # Optical metrology (collector only): path along the line of sight, m.
  - name: metrology
    kind: sensor
    device: metrology
    optional: true
    offset: 0x0240
    size: 40
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: path, offset: 32, type: f64, map: path_m}
  # Beam tracker (collector only): the angle tracker on the metrology beam, bearing of the
  # combiner's beam port in the metrology node's axes (+z along the beam) and a coarse range.
  - name: beam_tracker
    kind: sensor
    device: beam_tracker
    optional: true
    offset: 0x02c0
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: range, offset: 32, type: f64, map: range_m}
      - {name: bearing_x, offset: 40, type: f64, map: bearing.x}
      - {name: bearing_y, offset: 48, type: f64, map: bearing.y}
      - {name: bearing_z, offset: 56, type: f64, map: bearing.z}
  # Wheel tachometers, rad/s relative to the body.
  - name: wheel_tach
    kind: sensor
    device: rw1
    offset: 0x0280
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: speed_1, offset: 32, type: f64, device: rw1, map: speed_rad_s}
      - {name: speed_2, offset: 40, type: f64, device: rw2, map: speed_rad_s}
      - {name: speed_3, offset: 48, type: f64, device: rw3, map: speed_rad_s}
      - {name: speed_4, offset: 56, type: f64, device: rw4, map: speed_rad_s}
  # Reaction wheel motor torque commands, N m.
  - name: wheels
    kind: command
    offset: 0x0400
    size: 40
    fields:
      - {name: rw1_torque, offset: 8, type: f64, device: rw1, map: torque_N_m}
      - {name: rw2_torque, offset: 16, type: f64, device: rw2, map: torque_N_m}
      - {name: rw3_torque, offset: 24, type: f64, device: rw3, map: torque_N_m}
      - {name: rw4_torque, offset: 32, type: f64, device: rw4, map: torque_N_m}
  # Thruster valves, 16 bytes each: mode (0 off, 1 on, 2 pulse), seq (the simulator acts on a
  # command when seq changes), pulse width in us (mode 2).
  - name: thrusters
    kind: command
    offset: 0x0440
    size: 264
    fields:
      - {name: t01_mode, offset: 8, type: u32, device: t01, map: mode}
      - {name: t01_seq, offset: 12, type: u32, device: t01, map: seq}
      - {name: t01_pulse_us, offset: 16, type: u32, lsb: 1.0e-6, device: t01, map: pulse_width_s}
      - {name: t02_mode, offset: 24, type: u32, device: t02, map: mode}
      - {name: t02_seq, offset: 28, type: u32, device: t02, map: seq}
      - {name: t02_pulse_us, offset: 32, type: u32, lsb: 1.0e-6, device: t02, map: pulse_width_s}
      - {name: t03_mode, offset: 40, type: u32, device: t03, map: mode}
      - {name: t03_seq, offset: 44, type: u32, device: t03, map: seq}
      - {name: t03_pulse_us, offset: 48, type: u32, lsb: 1.0e-6, device: t03, map: pulse_width_s}
      - {name: t04_mode, offset: 56, type: u32, device: t04, map: mode}
      - {name: t04_seq, offset: 60, type: u32, device: t04, map: seq}
      - {name: t04_pulse_us, offset: 64, type: u32, lsb: 1.0e-6, device: t04, map: pulse_width_s}
      - {name: t05_mode, offset: 72, type: u32, device: t05, map: mode}
      - {name: t05_seq, offset: 76, type: u32, device: t05, map: seq}
      - {name: t05_pulse_us, offset: 80, type: u32, lsb: 1.0e-6, device: t05, map: pulse_width_s}
      - {name: t06_mode, offset: 88, type: u32, device: t06, map: mode}
      - {name: t06_seq, offset: 92, type: u32, device: t06, map: seq}
      - {name: t06_pulse_us, offset: 96, type: u32, lsb: 1.0e-6, device: t06, map: pulse_width_s}
      - {name: t07_mode, offset: 104, type: u32, device: t07, map: mode}
      - {name: t07_seq, offset: 108, type: u32, device: t07, map: seq}
      - {name: t07_pulse_us, offset: 112, type: u32, lsb: 1.0e-6, device: t07, map: pulse_width_s}
      - {name: t08_mode, offset: 120, type: u32, device: t08, map: mode}
      - {name: t08_seq, offset: 124, type: u32, device: t08, map: seq}
      - {name: t08_pulse_us, offset: 128, type: u32, lsb: 1.0e-6, device: t08, map: pulse_width_s}
      - {name: t09_mode, offset: 136, type: u32, device: t09, map: mode}
      - {name: t09_seq, offset: 140, type: u32, device: t09, map: seq}
      - {name: t09_pulse_us, offset: 144, type: u32, lsb: 1.0e-6, device: t09, map: pulse_width_s}
      - {name: t10_mode, offset: 152, type: u32, device: t10, map: mode}
      - {name: t10_seq, offset: 156, type: u32, device: t10, map: seq}
      - {name: t10_pulse_us, offset: 160, type: u32, lsb: 1.0e-6, device: t10, map: pulse_width_s}
      - {name: t11_mode, offset: 168, type: u32, device: t11, map: mode}
      - {name: t11_seq, offset: 172, type: u32, device: t11, map: seq}
      - {name: t11_pulse_us, offset: 176, type: u32, lsb: 1.0e-6, device: t11, map: pulse_width_s}
      - {name: t12_mode, offset: 184, type: u32, device: t12, map: mode}
      - {name: t12_seq, offset: 188, type: u32, device: t12, map: seq}
      - {name: t12_pulse_us, offset: 192, type: u32, lsb: 1.0e-6, device: t12, map: pulse_width_s}
      - {name: t13_mode, offset: 200, type: u32, device: t13, map: mode}
      - {name: t13_seq, offset: 204, type: u32, device: t13, map: seq}
      - {name: t13_pulse_us, offset: 208, type: u32, lsb: 1.0e-6, device: t13, map: pulse_width_s}
      - {name: t14_mode, offset: 216, type: u32, device: t14, map: mode}
      - {name: t14_seq, offset: 220, type: u32, device: t14, map: seq}
      - {name: t14_pulse_us, offset: 224, type: u32, lsb: 1.0e-6, device: t14, map: pulse_width_s}
      - {name: t15_mode, offset: 232, type: u32, device: t15, map: mode}
      - {name: t15_seq, offset: 236, type: u32, device: t15, map: seq}
      - {name: t15_pulse_us, offset: 240, type: u32, lsb: 1.0e-6, device: t15, map: pulse_width_s}
      - {name: t16_mode, offset: 248, type: u32, device: t16, map: mode}
      - {name: t16_seq, offset: 252, type: u32, device: t16, map: seq}
      - {name: t16_pulse_us, offset: 256, type: u32, lsb: 1.0e-6, device: t16, map: pulse_width_s}
  # The formation flight software's own telemetry (kind telemetry: written by the FSW,
  # fsw/apps/tpf_formation, recorded by the simulator as fsw.status.<field> columns). Positions
  # are relative to the leader (the combiner), inertial axes.
  - name: status
    kind: telemetry
    offset: 0x0600
    size: 256
    fields:
      - {name: mode, offset: 8, type: u32, map: mode}                      # 0 waiting, 1 coarse, 2 fine (metrology), 3 leader, 4 coasting
      - {name: step, offset: 12, type: u32, map: step}                     # manoeuvres of the plan started
      - {name: pos_x, offset: 16, type: f64, map: position_m.x}            # estimated p_self - p_leader, m
      - {name: pos_y, offset: 24, type: f64, map: position_m.y}
      - {name: pos_z, offset: 32, type: f64, map: position_m.z}
      - {name: vel_x, offset: 40, type: f64, map: velocity_m_s.x}          # its rate, m/s
      - {name: vel_y, offset: 48, type: f64, map: velocity_m_s.y}
      - {name: vel_z, offset: 56, type: f64, map: velocity_m_s.z}
      - {name: ref_x, offset: 64, type: f64, map: reference_m.x}           # reference p_self - p_leader, m
      - {name: ref_y, offset: 72, type: f64, map: reference_m.y}
      - {name: ref_z, offset: 80, type: f64, map: reference_m.z}
      - {name: theta, offset: 88, type: f64, map: array_angle_rad}         # the plan's array angle
      - {name: plan_time, offset: 96, type: f64, map: formation_time_s}    # the time the plan runs on
      - {name: yaw_ref, offset: 104, type: f64, map: yaw_reference_rad}    # attitude reference yaw
      - {name: att_err, offset: 112, type: f64, map: attitude_error_rad}   # |estimate vs reference|
      - {name: clock_offset_0, offset: 120, type: i64, map: clock_offset_ns.0}  # spacecraft K's SCLK - own SCLK, ns
      - {name: clock_offset_1, offset: 128, type: i64, map: clock_offset_ns.1}  # (a collector estimates the leader's)
      - {name: clock_offset_2, offset: 136, type: i64, map: clock_offset_ns.2}
      - {name: clock_offset_3, offset: 144, type: i64, map: clock_offset_ns.3}
      - {name: clock_offset_4, offset: 152, type: i64, map: clock_offset_ns.4}
      - {name: clock_valid, offset: 160, type: u32, map: clock_valid}          # bit K: clock_offset_K is valid
      - {name: manoeuvres, offset: 164, type: u32, map: manoeuvres}            # manoeuvres started
      - {name: manoeuvre_sclk_ns, offset: 168, type: i64, map: manoeuvre_start_sclk_ns}  # own SCLK of the last start
      - {name: clock_drift_ppm, offset: 176, type: f64, map: clock_drift_ppm}  # rate of the leader's offset
      - {name: sync_rtt, offset: 184, type: i64, map: round_trip_ns}           # last sync round trip
      - {name: isc_received, offset: 192, type: u32, map: isc_received}
      - {name: isc_sent, offset: 196, type: u32, map: isc_sent}
      - {name: fine_count, offset: 200, type: u32, map: fine_measurements}     # metrology fixes used
      - {name: wheel_momentum, offset: 208, type: f64, map: wheel_momentum_N_m_s}  # |net wheel momentum|
      - {name: impulse, offset: 216, type: f64, map: impulse_N_s}              # thruster impulse commanded
      - {name: thrust, offset: 224, type: f64, map: thrust_N}                  # |mean thruster force| this period
