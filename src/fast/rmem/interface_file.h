// Interface-definition files (interfaces/<vehicle>.yaml): the register layout of one vehicle type's
// reflective-memory block, one file for the flight software's generated header (rmem_gen) and the
// simulator (this reader), so both sides come from one file; the layout hash proves it at open.
//
//   interface: fct_robot          # C identifier; prefixes the generated names
//   version: 1                    # block format version (layout.h)
//   byte_order: big               # every register; version 1 knows only big
//   size: 0x4000                  # bytes of the block
//   mailboxes: {to_fsw: 0x3000, from_fsw: 0x3800, slots: 8, slot_bytes: 192}
//   cds: {offset: 0x4000, size: 0x4000}  # optional: the flight software's critical data store
//                                        # (64-byte aligned, a multiple of 64 bytes, inside the
//                                        # block, overlapping nothing; a 32-byte header, then the
//                                        # state: layout.h, fsw_hal.h fsw_cds_*)
//   blocks:
//     - name: gyro                # C identifier
//       kind: sensor              # sensor (simulator writes) or command (flight software writes)
//       device: gyro              # the device whose sample fills it (fields may name their own)
//       optional: false           # true: skipped when the spacecraft lacks the device
//       offset: 0x100             # 64-byte aligned, >= 0x100
//       size: 64                  # multiple of 8; the sequence word takes bytes 0..7
//       fields:
//         - {name: rate_x, offset: 24, type: f64, map: rate_rad_s.x}
//         - {name: count_x, offset: 32, type: i32, lsb: 1.0e-7, map: rate_rad_s.x}
//
// Numbers are decimal or 0x hexadecimal. Errors name FILE:LINE:COL and the key:
//   interfaces/x.yaml:12:15: key 'blocks[0].fields[1].type': unknown type 'float' (expected u32, i32,
//   u64, i64, f32 or f64)
#pragma once

#include <string>

#include "fast/core/error.h"
#include "fast/rmem/layout.h"

namespace fast::rmem {

// Reads and validates an interface file (Layout::Validate).
core::Result<Layout> LoadInterface(const std::string& path);
// The same from text (`file` names it in errors).
core::Result<Layout> ParseInterface(const std::string& text, const std::string& file);

}  // namespace fast::rmem
