// Checkpoints of a run: the whole mutable state of a lockstep run between windows, written to
// RUN_DIR/checkpoints/ as the run goes, from which `fast run --resume` continues it to the same
// telemetry, events, ISC records and telemetry_sha256 as the uninterrupted run.
//
// A checkpoint file (tNNNNNNNNNNNNms.ckpt, the simulated time in ms) is a fixed header then a
// payload:
//   header   magic "FASTCKPT", format version, byte-order mark, the scenario hash (SHA-256 of the
//            resolved scenario text and of every vehicle file it names), the build id (the GNU
//            build-id of the executable that wrote it), the simulated time, the length of the
//            journal it continues, the payload's length and CRC-32C, and the header's own CRC-32C;
//   payload  the resolved scenario (what the resumed run runs: no scenario file is read again), the
//            spacecraft indices this process ran, each flight-software block's image (loaded into
//            the new blocks before the programs start), then the simulation's state (formation,
//            spacecraft, devices, integrators, links, bridges, events).
// It is written to a temporary file in the same directory, synced, renamed over its name and the
// directory synced: a crash leaves the previous checkpoints and never a torn one.
//
// The outputs accumulated so far (telemetry rows, formation samples, ISC records) are not repeated
// in every checkpoint: RUN_DIR/checkpoints/journal.bin holds them as chunks appended (and synced)
// before each checkpoint is renamed, each chunk the rows since the previous one, with its own
// length and CRC-32C. A checkpoint names the journal length it continues; resuming reads that
// prefix and ignores anything after it (the chunk of a checkpoint that was never renamed).
//
// Reading refuses, each with its own message and without touching the run directory: a file that
// is not a checkpoint (magic), another format version or byte order, another scenario, another
// build, a corrupt header or payload (CRC), a truncated file, a journal shorter than the checkpoint
// needs or with a corrupt chunk.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/error.h"
#include "fast/core/time.h"

namespace fast::run {

inline constexpr char kCheckpointMagic[8] = {'F', 'A', 'S', 'T', 'C', 'K', 'P', 'T'};
// Bumped whenever a part's byte layout changes (2: the ISC links' transmitter and transmit queue).
inline constexpr std::uint32_t kCheckpointVersion = 2;
inline constexpr std::uint32_t kByteOrderMark = 0x01020304;

struct CheckpointHeader {
  std::uint32_t version = kCheckpointVersion;
  std::uint32_t byte_order = kByteOrderMark;
  std::array<std::uint8_t, 32> scenario_hash{};
  std::string build_id;  // hex, at most 64 digits
  core::SimTime time;
  std::uint64_t journal_bytes = 0;
  std::uint64_t payload_bytes = 0;
  std::uint32_t payload_crc = 0;
};
inline constexpr std::size_t kCheckpointHeaderBytes = 160;

// What a checkpoint holds, read back.
struct Checkpoint {
  CheckpointHeader header;
  std::filesystem::path file;
  std::string scenario_text;                          // the resolved scenario
  std::vector<int> local;                             // spacecraft indices the writing process ran
  std::vector<std::vector<std::uint8_t>> fsw_images;  // by spacecraft index; empty: none
  std::vector<std::uint8_t> state;                    // Simulation::Save
};

// The GNU build-id of this executable (hex), or, when it has none, a SHA-256 of its file.
const std::string& BuildId();
// SHA-256 of the resolved scenario text and of the vehicle files it names.
std::array<std::uint8_t, 32> ScenarioHash(const std::string& resolved_text,
                                          const std::vector<std::string>& vehicle_files);
// The checkpoint file name for simulated time t: "t0000000060000ms.ckpt".
std::string CheckpointName(core::SimTime t);
// Where the checkpoints of a run directory go: RUN_DIR/checkpoints/tNNNms.ckpt and journal.bin for
// an embedded run; for each process of a split run (`fast run --processes`, `fast spacecraft`)
// RUN_DIR/checkpoints/tNNNms/PROCESS.ckpt (the directory is the checkpoint of the whole run, one file
// per spacecraft process) and RUN_DIR/checkpoints/PROCESS.journal.
std::filesystem::path CheckpointPath(const std::filesystem::path& checkpoints, core::SimTime t,
                                     const std::string& process);
std::filesystem::path JournalPath(const std::filesystem::path& checkpoints, const std::string& process);
// The journal a checkpoint file continues (beside it, or, a split run's, beside its directory).
std::filesystem::path JournalOf(const std::filesystem::path& checkpoint, const std::string& process);

// Reads and checks a checkpoint: magic, version, byte order, header CRC, length, payload CRC, and
// that it was written by this build. Each refusal says which check failed.
core::Result<Checkpoint> ReadCheckpoint(const std::filesystem::path& path);

// The outputs journal beside the checkpoints (checkpoints/journal.bin).
class Journal {
 public:
  // Opens (creating) `path` for appending after `keep` bytes (what the last checkpoint continues:
  // anything after it is cut off).
  static core::Result<Journal> Open(const std::filesystem::path& path, std::uint64_t keep);
  Journal(Journal&&) noexcept;
  Journal& operator=(Journal&&) noexcept;
  ~Journal();
  // Appends one chunk and syncs it; returns the journal's new length.
  core::Result<std::uint64_t> Append(const std::vector<std::uint8_t>& chunk);
  std::uint64_t bytes() const { return bytes_; }

 private:
  Journal() = default;
  int fd_ = -1;
  std::uint64_t bytes_ = 0;
  std::filesystem::path path_;
};
// Checkpoints of a running simulation, written off the simulation's thread. Write encodes the
// checkpoint (what the run waits for, with the serialising of its state and chunk before it); a
// thread of its own then appends the journal chunk and syncs it, writes the checkpoint to its
// temporary file, syncs it, renames it into place and syncs the directory, so a checkpoint is never
// visible before what it refers to is on disk. A Write waits for the previous checkpoint's thread;
// an error there is returned by the next Write or by Finish, which waits for the last.
class CheckpointWriter {
 public:
  // `process` "": an embedded run's checkpoints, dir/tNNNms.ckpt; else one process's of a split
  // run, dir/tNNNms/PROCESS.ckpt (CheckpointPath).
  CheckpointWriter(std::filesystem::path dir, Journal journal, std::string process = {});
  ~CheckpointWriter();
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;
  // `c.header.journal_bytes` is set here (after the chunk).
  core::Status Write(std::vector<std::uint8_t> chunk, Checkpoint& c);
  core::Status Finish();
  std::uint64_t journal_bytes() const { return journal_.bytes(); }

 private:
  struct Sync;
  core::Status Wait();
  std::filesystem::path dir_;
  Journal journal_;
  std::string process_;
  std::unique_ptr<Sync> pending_;
};

// The chunks of the first `bytes` bytes of the journal at `path`, each checked.
core::Result<std::vector<std::vector<std::uint8_t>>> ReadJournal(const std::filesystem::path& path,
                                                                 std::uint64_t bytes);

}  // namespace fast::run
