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
interface: fct_robot
description: JPL FCT robot (vehicles/fct_robot.yaml)
version: 1
byte_order: big
size: 0x8000
# ISC mailboxes: 8 slots of 512 bytes each way (spacecraft::kMaxMessageBytes).
mailboxes: {to_fsw: 0x1000, from_fsw: 0x2400, slots: 8, slot_bytes: 512}
# The flight software's critical data store (fsw_hal.h, fsw_cds_*): fct_formation's state is
# 9.3 kB stored (16 kB: headroom for the program to grow).
cds: {offset: 0x4000, size: 0x4000}
blocks:
  # Gyro triad, node axes, rad/s.
  - name: gyro
    kind: sensor
    device: gyro
    offset: 0x0100
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: rate_x, offset: 32, type: f64, map: rate_rad_s.x}
      - {name: rate_y, offset: 40, type: f64, map: rate_rad_s.y}
      - {name: rate_z, offset: 48, type: f64, map: rate_rad_s.z}
  # Celestial sensor: attitude quaternion [w, x, y, z] of R_WS.
  - name: celestial
    kind: sensor
    device: celestial_sensor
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
  # Relative sensor (off unless a scenario enables it): range, m; bearing and position in node axes.
  - name: relative
    kind: sensor
    device: relative_sensor
    optional: true
    offset: 0x0180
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
  # Wheel tachometers: speed relative to the body, rad/s, and spin momentum, N m s.
  - name: wheel_tach
    kind: sensor
    device: rw_x
    offset: 0x0200
    size: 64
    fields:
      - {name: count, offset: 8, type: u32, map: count}        # samples published
      - {name: tick, offset: 16, type: i64, map: tick}         # simulation tick of the sample
      - {name: sclk_ns, offset: 24, type: i64, map: sclk_ns}   # SCLK time tag, ns
      - {name: speed_x, offset: 32, type: f64, device: rw_x, map: speed_rad_s}
      - {name: speed_y, offset: 40, type: f64, device: rw_y, map: speed_rad_s}
      - {name: speed_z, offset: 48, type: f64, device: rw_z, map: speed_rad_s}
  # Room position sensor (vehicle device room_sensor): range, bearing and position of the room's
  # ceiling beacon in node axes (the robot's position in the room is beacon - R_WN * position).
  - name: room
    kind: sensor
    device: room_sensor
    optional: true
    offset: 0x0240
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
  # Reaction wheel motor torque commands, N m (the body feels the opposite).
  - name: wheels
    kind: command
    offset: 0x0400
    size: 32
    fields:
      - {name: rw_x_torque, offset: 8, type: f64, device: rw_x, map: torque_N_m}
      - {name: rw_y_torque, offset: 16, type: f64, device: rw_y, map: torque_N_m}
      - {name: rw_z_torque, offset: 24, type: f64, device: rw_z, map: torque_N_m}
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
  # The flight software's own telemetry (kind telemetry: written by the FSW, recorded by the
  # simulator as fsw.status.<field> columns): its mode, its estimates and its clock-offset
  # estimates of the other robots (peer k's SCLK minus this robot's SCLK, ns; bit k of
  # clock_valid says the estimate of spacecraft id k is valid).
  - name: status
    kind: telemetry
    offset: 0x0600
    size: 192
    fields:
      - {name: mode, offset: 8, type: u32, map: mode}                    # FSW-defined mode number
      - {name: step, offset: 12, type: u32, map: step}                   # formation plan step
      - {name: pos_x, offset: 16, type: f64, map: position_m.x}          # estimated room position, m
      - {name: pos_y, offset: 24, type: f64, map: position_m.y}
      - {name: vel_x, offset: 32, type: f64, map: velocity_m_s.x}        # estimated velocity, m/s
      - {name: vel_y, offset: 40, type: f64, map: velocity_m_s.y}
      - {name: ref_x, offset: 48, type: f64, map: reference_m.x}         # commanded position, m
      - {name: ref_y, offset: 56, type: f64, map: reference_m.y}
      - {name: yaw_ref, offset: 64, type: f64, map: yaw_reference_rad}   # commanded platform yaw
      - {name: clock_offset_0, offset: 72, type: i64, map: clock_offset_ns.0}
      - {name: clock_offset_1, offset: 80, type: i64, map: clock_offset_ns.1}
      - {name: clock_offset_2, offset: 88, type: i64, map: clock_offset_ns.2}
      - {name: clock_offset_3, offset: 96, type: i64, map: clock_offset_ns.3}
      - {name: clock_valid, offset: 104, type: u32, map: clock_valid}
      - {name: manoeuvres, offset: 108, type: u32, map: manoeuvres}      # manoeuvres started
      - {name: manoeuvre_sclk_ns, offset: 112, type: i64, map: manoeuvre_start_sclk_ns}  # own SCLK of the last start
      - {name: sync_rtt_ns, offset: 120, type: i64, map: round_trip_ns}  # last clock-sync round trip
      - {name: isc_received, offset: 128, type: u32, map: isc_received}
      - {name: isc_sent, offset: 132, type: u32, map: isc_sent}
