// All of a formation's mutable state between lockstep windows as plain copyable data
// (DESIGN.md section 3: Compile -> FormationModel -> FormationData), and the two free functions
// that take it from a formation and put it into another built the same way.
//
// The shape, top down:
//   FormationData
//     now, window, exchanges          formation time, its window (a check), exchange counts
//     exchange, board, links          the window exchange (gone spacecraft, lost peers), the
//                                     relative board (every slot's near and far published node
//                                     states) and the ISC link model (queues, counters) in their
//                                     own checkpoint bytes (core/archive.h)
//     local, spacecraft               the local spacecraft's ids and each one's SpacecraftData:
//       SpacecraftData                executive counters and queues (spacecraft.h)
//         devices: DeviceState        per device: fault schedule state, kind state (device_state.h)
//         system: SystemData          q, u, continuous states (wheel momentum, tank mass), inputs
//         integrator: IntegratorState stats; CVODE's replay record
//         pps: PpsState               the PPS discipline (the SCLK itself has no mutable state)
// Everything is a value: a copy is independent of the formation it came from.
#pragma once

#include <cstdint>
#include <vector>

#include "fast/core/error.h"
#include "fast/spacecraft/formation.h"

namespace fast::spacecraft {

struct FormationData {
  SimTime now;
  SimTime window;
  ExchangeStats exchanges;
  std::vector<std::uint8_t> exchange;  // WindowExchange::Save
  std::vector<std::uint8_t> board;     // RelativeBoard::Save
  bool has_links = false;
  std::vector<std::uint8_t> links;         // LinkModel::Save
  std::vector<int> local;                  // ids of the local spacecraft, ascending
  std::vector<SpacecraftData> spacecraft;  // of each local spacecraft, in the order of `local`
};

// The formation's state (lockstep, between windows: after Start and a RunLockstep, before Finish).
FormationData Capture(const Formation& f);
// Puts `d` into a formation built and started the same way (same spacecraft, local ones, window and
// links); RunLockstep then continues from d.now as the captured formation's would. Every spacecraft's
// data is checked before anything changes, and a refusal names what differs.
core::Status Restore(Formation& f, const FormationData& d);

}  // namespace fast::spacecraft
