// Flight software of a run: for each spacecraft whose scenario names a
// program, its reflective-memory block (from the interface file of its vehicle type), the bridge
// between the block and the spacecraft's devices, and the program itself, started as a thread of
// this process (the embedded default; the program found by name in the build's registry,
// fsw/apps/fsw_registry.h) or as its own process (`fast fsw PROGRAM ...`), with its command line
// built from the scenario:
//   PROGRAM --block NAME --interface I --id K --count N --rti-hz R
//           [--leader L --centre x,y,z --slot ID:x,y,z ... --manoeuvre rotate:AT:DUR:DEG
//            --manoeuvre reconfigure:AT:DUR:x0,y0,z0,x1,...]   (the scenario's formation plan)
//           [--rate TASK:HZ ...]                                  (fsw.rates_hz)
//           [--KEY VALUE ...]                                     (fsw.parameters; lists joined by ',')
// A spacecraft whose flight software is built for the flight processor (`fsw: {arch: ppc}`, issue
// 9) runs the same program, with the same command line, from the PowerPC build of fsw/ under
// user-mode emulation, always as a process of its own:
//   QEMU -cpu 750 FSW_PPC PROGRAM ARGS...    (FSW_PPC: <build>/fsw/ppc/fsw-ppc, cmake/FswPpc.cmake)
// with the same interrupts, mailboxes, crash detection and clean-up as a native process.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/scenario/scenario.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::run {

struct FswHostOptions {
  std::string run_id;                    // names the blocks: /fast.<run_id>.<spacecraft>.rmem
  bool lockstep = true;                  // the bridge waits for each RTI's acknowledgement
  std::filesystem::path interfaces_dir;  // "": next to the vehicle files (../interfaces), else the build's
  std::string process_host;              // an executable that runs `HOST fsw PROGRAM ARGS...` (host: process)
  bool force_processes = false;          // every program as its own process
  // arch: ppc. "": the environment's FAST_FSW_PPC / FAST_QEMU_PPC, else the build's (FswPpcTools).
  std::filesystem::path ppc_program;  // the PowerPC multi-program binary, fsw-ppc
  std::filesystem::path qemu_ppc;     // qemu-ppc (package qemu-user)
  // Resuming a run: the saved block image of each spacecraft (indexed like spec.spacecraft; empty:
  // none), written into its fresh block before its program starts, so the program restores its
  // state from the block's critical data store (fsw_cds_restore) and the bridge's counters follow.
  const std::vector<std::vector<std::uint8_t>>* restore_images = nullptr;
};

// Where the PowerPC flight software and its emulator are, for arch: ppc: the options' paths, else
// the environment (FAST_FSW_PPC, FAST_QEMU_PPC), else the build's (<build>/fsw/ppc/fsw-ppc, and
// the qemu-ppc that configure found, else qemu-ppc on PATH). An error names what is missing and
// how to get it.
struct FswPpcTools {
  std::filesystem::path program, qemu;
};
core::Result<FswPpcTools> FindFswPpcTools(const FswHostOptions& o);
// The launch of program `program` with arguments `args` on PowerPC: QEMU -cpu 750 FSW_PPC PROGRAM ARGS...
std::vector<std::string> FswPpcCommand(const FswPpcTools& t, const std::string& program,
                                       const std::vector<std::string>& args);

struct FswEvent {
  std::int64_t true_ns = 0;
  std::string kind;     // fsw_lost
  std::string message;  // the bridge's report
};

class FswHost {
 public:
  // Creates the blocks and bridges of every spacecraft with flight software (call before the
  // spacecraft start: the bridge adds the FSW's telemetry columns) and starts the programs. `sc` is
  // indexed like spec.spacecraft; a null entry is a spacecraft run by another process (skipped).
  static core::Result<std::unique_ptr<FswHost>> Start(const scenario::FormationSpec& spec,
                                                      std::vector<spacecraft::Spacecraft*> sc,
                                                      const FswHostOptions& o);
  // Stops every program (the HAL returns FSW_STOP), waits for it and removes the blocks.
  ~FswHost();
  FswHost(const FswHost&) = delete;
  FswHost& operator=(const FswHost&) = delete;

  // Ends the run for the programs and waits for each (a process still running after 2 s is killed).
  void Stop();
  bool hosts(int spacecraft) const;
  std::int64_t missed_interrupts(int spacecraft) const;
  const std::vector<FswEvent>& events(int spacecraft) const;

  // Checkpoints, between lockstep windows (every program has acknowledged its last interrupt, so
  // each block's critical data store holds its program's state after that interrupt). Images: the
  // block of each spacecraft with flight software (empty for the others), for restore_images.
  std::vector<std::vector<std::uint8_t>> SaveImages() const;
  // The bridges' state and the events so far, per spacecraft with flight software.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

  struct Entry;

 private:
  FswHost() = default;
  std::vector<std::unique_ptr<Entry>> entries_;  // per spacecraft; null: no flight software
  bool stopped_ = false;
};

// The command line above (argv[1..]) for spacecraft i.
core::Result<std::vector<std::string>> FswArguments(const scenario::FormationSpec& spec, int i,
                                                    const std::string& block, const std::string& interface);

}  // namespace fast::run
