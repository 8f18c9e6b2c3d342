// Connects a spacecraft's devices to its reflective-memory block (paper Sections II.B,
// III.C, IV.A), through the executive's phase callbacks (spacecraft.h):
//   kDeliver         ISC messages delivered to this spacecraft go to the FSW's to_fsw mailbox;
//   kSensorsWritten  the SCLK register takes the tick's value; every sensor block whose device
//                    sampled this tick is published under its sequence lock (fields per the
//                    interface file's map: count, tick, sclk_ns, or a member of the sample);
//   kInterrupt       the RTI is raised (futex wake);
//   kCommands        lockstep: wait for the FSW's acknowledgement of this tick's RTI (timeout),
//                    then read the command blocks and apply them (wheel torque commands; thruster
//                    mode off/on/pulse when its seq changes) and send the FSW's outgoing mailbox
//                    messages with Spacecraft::Send. Real time: no wait; whatever the FSW has
//                    written by then applies.
//   telemetry blocks (written by the FSW) are decoded at kCommands into the columns
//                    fsw.<block>.<field> of the spacecraft's telemetry (Attach before Start).
// A killed or hung FSW is detected (an RTI not acknowledged in time, or the host saying the
// program ended), counted in fsw_missed_interrupts() and reported; the spacecraft keeps running
// with the last commands or with safed actuators (zero wheel torque, thrusters off), as configured,
// until the FSW acknowledges the latest RTI again.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/rmem/memory.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::devices {
class ReactionWheel;
class Thruster;
}  // namespace fast::devices

namespace fast::spacecraft {

enum class FswLossPolicy { kHoldLastCommands, kSafeActuators };

struct RmemBridgeOptions {
  std::string fsw_name = "fsw";                 // in reports
  bool lockstep = true;                         // wait for each RTI's acknowledgement before reading commands
  std::int64_t ack_timeout_ns = 1'000'000'000;  // lockstep, per RTI
  std::int64_t first_ack_timeout_ns = 10'000'000'000;  // the first RTI (the FSW starting up)
  rmem::WaitMode wait = rmem::WaitMode::kBlocking;
  FswLossPolicy on_loss = FswLossPolicy::kSafeActuators;
  // Real time: RTIs in a row without acknowledgement before the FSW counts as lost.
  int realtime_misses_to_lose = 10;
  // Optional: "" while the FSW runs, else how it ended ("killed by signal 9"); polled while waiting
  // so a dead FSW is seen at once rather than at the timeout.
  std::function<std::string()> fsw_status;
  // Where reports go besides reports() (default: standard error).
  std::function<void(const std::string&)> report;
};

class RmemBridge {
 public:
  // Resolves every block of mem's layout against sc's devices by name (an optional block whose
  // device is missing is skipped and listed in skipped()), registers the callbacks and sets the
  // run state to running. sc and mem must outlive the bridge's use; the bridge must outlive sc's
  // ticks.
  static core::Result<std::unique_ptr<RmemBridge>> Attach(Spacecraft& sc, rmem::ReflectiveMemory& mem,
                                                          RmemBridgeOptions options = {});
  ~RmemBridge();
  RmemBridge(const RmemBridge&) = delete;
  RmemBridge& operator=(const RmemBridge&) = delete;

  // Ends the run for the FSW (its HAL returns the stop indication).
  void Stop();

  std::int64_t fsw_missed_interrupts() const { return missed_; }
  std::int64_t fsw_losses() const { return losses_; }
  bool fsw_lost() const { return lost_; }
  std::int64_t published() const { return published_; }
  std::int64_t isc_to_fsw() const { return isc_to_fsw_; }
  std::int64_t isc_from_fsw() const { return isc_from_fsw_; }
  std::int64_t isc_dropped_to_fsw() const { return isc_dropped_; }
  const std::vector<std::string>& reports() const { return reports_; }
  const std::vector<std::string>& skipped() const { return skipped_; }

  // The bridge's own state between ticks: interrupt bookkeeping, FSW loss, counters, reports, the
  // sensor blocks' publish counts and the thrusters' last command sequence numbers. The block's
  // bytes (registers, mailboxes, the FSW's saved state) are the ReflectiveMemory's to save.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

  struct SensorPlan;
  struct CommandPlan;

 private:
  RmemBridge(Spacecraft& sc, rmem::ReflectiveMemory& mem, RmemBridgeOptions o);
  void OnDeliver(TickContext& ctx);
  void OnSensors(TickContext& ctx);
  void OnInterrupt(TickContext& ctx);
  void OnCommands(TickContext& ctx);
  bool WaitForAck(std::uint32_t irq, std::int64_t timeout_ns, std::string* why);
  void ApplyCommands(TickContext& ctx);
  void ReadFswTelemetry();
  void DrainOutgoing();
  void Lose(TickContext& ctx, const std::string& why);
  void Safe(TickContext& ctx);
  void Report(std::string s);

  Spacecraft& sc_;
  rmem::ReflectiveMemory& mem_;
  RmemBridgeOptions o_;
  std::vector<std::unique_ptr<SensorPlan>> sensors_;
  std::vector<std::unique_ptr<CommandPlan>> commands_;
  std::vector<devices::ReactionWheel*> wheels_;
  std::vector<devices::Thruster*> thrusters_;
  std::vector<std::uint8_t> image_, mail_;
  std::vector<std::string> fsw_columns_;
  std::vector<std::pair<const rmem::Block*, const rmem::Field*>> fsw_fields_;
  std::vector<double>* fsw_values_ = nullptr;
  std::uint32_t pending_irq_ = 0;  // raised this tick, 0: none
  std::uint32_t last_irq_ = 0;
  bool first_ = true;
  bool lost_ = false;
  int rt_misses_in_row_ = 0;
  std::int64_t missed_ = 0, losses_ = 0, published_ = 0;
  std::int64_t isc_to_fsw_ = 0, isc_from_fsw_ = 0, isc_dropped_ = 0;
  std::vector<std::string> reports_, skipped_;
};

}  // namespace fast::spacecraft
