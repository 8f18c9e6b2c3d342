# A small interface for the reflective-memory tests (src/fast/rmem): a rigid body with a gyro,
# three reaction wheels and two thrusters, a block for the torn-read stress test and one for the
# byte-order test (those three optional: no device fills them). Format as in interfaces/fct_robot.yaml.
interface: test_rig
version: 1
byte_order: big
size: 0x1000
mailboxes: {to_fsw: 0x800, from_fsw: 0xA00, slots: 4, slot_bytes: 64}
# The flight software's critical data store (rate_damping and the CDS test program in fsw/tests:
# under 300 bytes stored).
cds: {offset: 0xC00, size: 0x400}
blocks:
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
  - name: wheels
    kind: command
    offset: 0x0140
    size: 32
    fields:
      - {name: rw_x_torque, offset: 8, type: f64, device: rw_x, map: torque_N_m}
      - {name: rw_y_torque, offset: 16, type: f64, device: rw_y, map: torque_N_m}
      - {name: rw_z_torque, offset: 24, type: f64, device: rw_z, map: torque_N_m}
  # Thruster valves, 16 bytes each: mode (0 off, 1 on, 2 pulse), seq (the simulator acts on a
  # command when seq changes), pulse width in us (mode 2).
  - name: thrusters
    kind: command
    offset: 0x0180
    size: 40
    fields:
      - {name: t1_mode, offset: 8, type: u32, device: t1, map: mode}
      - {name: t1_seq, offset: 12, type: u32, device: t1, map: seq}
      - {name: t1_pulse_us, offset: 16, type: u32, lsb: 1.0e-6, device: t1, map: pulse_width_s}
      - {name: t2_mode, offset: 24, type: u32, device: t2, map: mode}
      - {name: t2_seq, offset: 28, type: u32, device: t2, map: seq}
      - {name: t2_pulse_us, offset: 32, type: u32, lsb: 1.0e-6, device: t2, map: pulse_width_s}
  # Torn-read test: every field derived from one counter.
  - name: stress
    kind: sensor
    optional: true
    device: counter
    offset: 0x0200
    size: 128
    fields:
      - {name: w0, offset: 8, type: u64, map: counter}
      - {name: w1, offset: 16, type: i64, map: counter}
      - {name: w2, offset: 24, type: f64, map: counter}
      - {name: w3, offset: 32, type: u64, map: counter}
      - {name: w4, offset: 40, type: i64, map: counter}
      - {name: w5, offset: 48, type: f64, map: counter}
      - {name: w6, offset: 56, type: u64, map: counter}
      - {name: w7, offset: 64, type: i64, map: counter}
      - {name: w8, offset: 72, type: f64, map: counter}
      - {name: w9, offset: 80, type: u64, map: counter}
      - {name: w10, offset: 88, type: i64, map: counter}
      - {name: w11, offset: 96, type: f64, map: counter}
      - {name: w12, offset: 104, type: u64, map: counter}
      - {name: w13, offset: 112, type: i64, map: counter}
      - {name: w14, offset: 120, type: f64, map: counter}
  # Byte-order test: one register written from each side.
  - name: regs
    kind: sensor
    optional: true
    device: none
    offset: 0x0280
    size: 16
    fields:
      - {name: word, offset: 8, type: u32, map: test}
  - name: regs_fsw
    kind: command
    optional: true
    device: none
    offset: 0x02c0
    size: 16
    fields:
      - {name: word, offset: 8, type: u32, map: test}
