// The register layout of a reflective-memory block (paper Section II.B;
// DESIGN.md section 5), as read from an interface-definition file (interfaces/<vehicle>.yaml, see
// interface_file.h) and shared with the flight software through the generated C header
// (rmem_gen.cc). Every register is big-endian, as on the VME-era flight hardware, with an explicit
// width and a fixed offset; nothing is left to a compiler's layout.
//
// Format version 1 fixes the system region (offsets in bytes, all registers big-endian):
//   0x000 header     magic u32, version u32, layout_hash u64, size u32, owner_pid u32, run_state
//                    u32, fsw_pid u32, mailbox to_fsw offset u32, from_fsw offset u32, slots u32,
//                    slot_bytes u32, owner start time u64 (pid reuse guard), CDS offset u32, CDS
//                    size u32 (0: no CDS region)
//   0x040 sclk       a register block (below): sclk_ns i64 at +8, tick i64 at +16
//   0x080 interrupt  irq u32 (futex word: RTIs raised), fsw_waiting u32
//   0x0C0 ack        ack u32 (futex word: last RTI the FSW acknowledged), sim_waiting u32,
//                    fsw_overruns u32 (RTIs the FSW skipped, counted by the HAL)
// and vehicle regions start at 0x100, each 64-byte aligned:
//   register block  seq u32 (sequence lock: odd while written) at +0, 4 bytes reserved, fields
//                   from +8, naturally aligned; sensor blocks are written by the simulator,
//                   command blocks by the flight software, each read under the sequence lock;
//   mailbox         a ring of fixed-size slots, one per direction: head u32 at +0 (producer),
//                   tail u32 at +64 (consumer), slots from +128; a slot is from u32, to u32,
//                   sclk_ns i64, size u32, reserved u32, data[slot_bytes] (stride rounded to 8);
//   CDS             (optional, one per block) the flight software's critical data store: its state
//                   block, saved by the HAL at every acknowledgement, restored after a restart
//                   (fsw_hal.h, fsw_cds_*): header (below) then the state, big-endian, packed in
//                   the order of the program's field description.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"

namespace fast::rmem {

inline constexpr std::uint32_t kMagic = 0x524D454D;  // "RMEM"
inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::uint32_t kMaxBlockBytes = 1u << 26;

// System region of format version 1.
namespace off {
inline constexpr std::uint32_t kMagic = 0x00, kVersion = 0x04, kLayoutHash = 0x08, kSize = 0x10,
                               kOwnerPid = 0x14, kRunState = 0x18, kFswPid = 0x1C, kMboxToFsw = 0x20,
                               kMboxFromFsw = 0x24, kMboxSlots = 0x28, kMboxSlotBytes = 0x2C,
                               kOwnerStart = 0x30, kCdsOffset = 0x38, kCdsSize = 0x3C;
inline constexpr std::uint32_t kSclkBlock = 0x40, kSclkNs = 0x48, kSclkTick = 0x50;
inline constexpr std::uint32_t kIrq = 0x80, kFswWaiting = 0x84;
inline constexpr std::uint32_t kAck = 0xC0, kSimWaiting = 0xC4, kFswOverruns = 0xC8;
inline constexpr std::uint32_t kVehicle = 0x100;  // first byte of the vehicle regions
}  // namespace off

inline constexpr std::uint32_t kBlockHeaderBytes = 8;  // seq u32 + reserved u32
inline constexpr std::uint32_t kMboxHeadOffset = 0, kMboxTailOffset = 64, kMboxSlotsOffset = 128;
// Slot: from u32, to u32, sclk_ns i64 (the sender's time tag), size u32, reserved u32, rx_sclk_ns
// i64 (the receiver's SCLK when the message arrived, as a radio's receive timestamp; 0 outbound).
inline constexpr std::uint32_t kSlotHeaderBytes = 32;

// CDS region header (every word big-endian; the HAL writes it, the simulator reads it and sets
// kCdsRestorePending in an image it loads):
//   +0 seq u32 (sequence lock: odd while the HAL writes), +4 flags u32, +8 bytes u32 (of the state),
//   +12 reserved u32, +16 description hash u64 (of the program's field description), +24 irq u32
//   (the interrupt whose cycle the state is the end of), +28 reserved u32; the state from +32.
namespace cds {
inline constexpr std::uint32_t kSeq = 0, kFlags = 4, kBytes = 8, kHash = 16, kIrq = 24;
inline constexpr std::uint32_t kHeaderBytes = 32;
inline constexpr std::uint32_t kValid = 1u;           // flags: a state has been saved
inline constexpr std::uint32_t kRestorePending = 2u;  // flags: the next fsw_cds_restore takes it
}  // namespace cds

enum class RunState : std::uint32_t { kCreating = 0, kRunning = 1, kStopped = 2 };

enum class FieldType : std::uint8_t { kU32, kI32, kU64, kI64, kF32, kF64 };
const char* FieldTypeName(FieldType t);
std::uint32_t FieldTypeBytes(FieldType t);
bool IsInteger(FieldType t);

// One register of a block. `map` says what the simulator puts in it (sensor blocks: a member of the
// device's sample, e.g. "rate_rad_s.x", "tick", "sclk_ns") or does with it (command blocks: e.g.
// "torque_N_m" of a reaction wheel; "mode", "pulse_width_s", "seq" of a thruster). Integer fields
// of real quantities carry their least significant bit `lsb` (raw = round(value / lsb)).
struct Field {
  std::string name;
  std::uint32_t offset = 0;  // within the block, >= kBlockHeaderBytes
  FieldType type = FieldType::kU32;
  double lsb = 0;      // 0: none (floating-point fields, or integer quantities such as tick)
  std::string device;  // the device it concerns (default: the block's)
  std::string map;
};

// kTelemetry: written by the flight software like a command block, recorded by the simulator in
// the spacecraft's telemetry (fsw.<block>.<field> columns): the FSW's own estimates and modes.
enum class BlockKind : std::uint8_t { kSensor, kCommand, kTelemetry };
const char* BlockKindName(BlockKind k);

struct Block {
  std::string name;
  BlockKind kind = BlockKind::kSensor;
  std::string device;  // default device of its fields (may be empty for command blocks)
  std::uint32_t offset = 0;
  std::uint32_t size = 0;
  bool optional = false;  // the bridge skips it when the spacecraft lacks the device
  std::vector<Field> fields;
  const Field* Find(std::string_view field) const;
};

struct Mailboxes {
  std::uint32_t to_fsw_offset = 0, from_fsw_offset = 0;
  std::uint32_t slots = 0, slot_bytes = 0;
  // Bytes of one slot and of one direction's ring.
  std::uint32_t stride() const { return kSlotHeaderBytes + (slot_bytes + 7) / 8 * 8; }
  std::uint32_t ring_bytes() const { return kMboxSlotsOffset + slots * stride(); }
};

// The critical data store region; size 0: none.
struct CdsRegion {
  std::uint32_t offset = 0, size = 0;
  bool present() const { return size != 0; }
  // Bytes of state it holds.
  std::uint32_t capacity() const { return size > cds::kHeaderBytes ? size - cds::kHeaderBytes : 0; }
};

struct Layout {
  std::string name;  // the interface (vehicle type); a C identifier
  std::uint32_t version = kVersion;
  std::uint32_t size = 0;  // bytes of the whole block
  std::vector<Block> blocks;
  Mailboxes mailboxes;
  CdsRegion cds;

  // Every region inside the block, 64-byte aligned, no overlaps; fields naturally aligned, inside
  // their block and past its sequence word, not overlapping; names unique C identifiers.
  core::Status Validate() const;
  // The canonical text the hash is taken over (every offset, width, type, lsb, name and mapping).
  std::string Canonical() const;
  // FNV-1a 64 of Canonical().
  std::uint64_t Hash() const;
  const Block* Find(std::string_view block) const;
};

std::uint64_t Fnv1a64(std::string_view s);

}  // namespace fast::rmem
