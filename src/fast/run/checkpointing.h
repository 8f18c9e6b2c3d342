// Checkpoints of a Simulation as a run takes them (checkpoint.h has the files): the restore of a
// checkpoint into a freshly built simulation, and the function Simulation::Run calls at each
// checkpoint time. Shared by the embedded run (run.h) and each process of a split run
// (processes.h), which differ only in where their files go (CheckpointPath, JournalPath).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "fast/core/error.h"
#include "fast/run/checkpoint.h"
#include "fast/run/simulation.h"
#include "fast/scenario/scenario.h"

namespace fast::run {

// How a refused checkpoint is told apart from a failed run (exit status 2 of `fast run`).
inline constexpr std::string_view kRefusedCheckpoint = "checkpoint refused: ";
core::Error RefusedCheckpoint(const std::string& why);

// Reads, checks and parses a checkpoint: the file itself (ReadCheckpoint), its scenario (which
// must still load and hash as it did: the vehicle files unchanged) and, when `expect` is given,
// that it is of that scenario (compared with the checkpoint's duration and seed). Errors are
// refusals (kRefusedCheckpoint).
struct ResumePoint {
  Checkpoint checkpoint;
  scenario::FormationSpec spec;
  std::string process;  // the spacecraft process of a split run that wrote it; "": an embedded run
};
core::Result<ResumePoint> OpenCheckpoint(const std::filesystem::path& file,
                                         const scenario::FormationSpec* expect = nullptr);

// The vehicle files a scenario names (part of its hash).
std::vector<std::string> VehicleFiles(const scenario::FormationSpec& spec);

// Loads a checkpoint into `sim` (built from its scenario with its flight-software images): the
// journal's outputs up to the checkpoint, then the state. `process` "" for an embedded run.
core::Status Restore(Simulation& sim, const Checkpoint& c, const std::string& process);

// Writes `sim`'s checkpoints into `checkpoints` (RUN_DIR/checkpoints) for `process` ("" embedded).
// When resuming (`from`), the journal goes on from the checkpoint's: copied into this run
// directory's journal when it is another.
class Checkpointing {
 public:
  static core::Result<std::unique_ptr<Checkpointing>> Start(Simulation& sim,
                                                            const scenario::FormationSpec& spec,
                                                            const std::filesystem::path& checkpoints,
                                                            const std::string& process,
                                                            const Checkpoint* from);
  // For Simulation::Run.
  std::function<core::Status(core::SimTime)> Function();
  // Waits for the last checkpoint to be on disk.
  core::Status Finish() { return writer_->Finish(); }

 private:
  Checkpointing() = default;
  Simulation* sim_ = nullptr;
  std::optional<CheckpointWriter> writer_;
  OutputCursor cursor_;
  Checkpoint ck_;
};

}  // namespace fast::run
