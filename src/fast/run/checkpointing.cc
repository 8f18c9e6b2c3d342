#include "fast/run/checkpointing.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <system_error>
#include <vector>

namespace fast::run {

namespace fs = std::filesystem;

namespace {

// Copies the first `bytes` bytes of `from` to `to`.
core::Status CopyPrefix(const fs::path& from, const fs::path& to, std::uint64_t bytes) {
  std::ifstream in(from, std::ios::binary);
  std::ofstream out(to, std::ios::binary | std::ios::trunc);
  std::vector<char> buf(1 << 16);
  std::uint64_t left = bytes;
  while (left > 0 && in) {
    const auto n = static_cast<std::streamsize>(std::min<std::uint64_t>(left, buf.size()));
    in.read(buf.data(), n);
    out.write(buf.data(), in.gcount());
    left -= static_cast<std::uint64_t>(in.gcount());
  }
  out.flush();
  if (left != 0 || !out)
    return core::Error{fmt::format("{}: cannot copy the journal into {}", from.string(), to.string())};
  return {};
}

// The name of the process that wrote a checkpoint ("" when it ran every spacecraft).
std::string ProcessOf(const Checkpoint& c, const scenario::FormationSpec& spec) {
  if (c.local.size() == spec.spacecraft.size()) return {};
  return c.local.size() == 1 && c.local[0] >= 0 &&
                 static_cast<std::size_t>(c.local[0]) < spec.spacecraft.size()
             ? spec.spacecraft[static_cast<std::size_t>(c.local[0])].name
             : std::string("?");
}

}  // namespace

core::Error RefusedCheckpoint(const std::string& why) {
  return core::Error{std::string(kRefusedCheckpoint) + why};
}

std::vector<std::string> VehicleFiles(const scenario::FormationSpec& spec) {
  std::vector<std::string> v;
  for (const auto& s : spec.spacecraft) v.push_back(s.vehicle_file);
  return v;
}

core::Result<ResumePoint> OpenCheckpoint(const fs::path& file, const scenario::FormationSpec* expect) {
  auto c = ReadCheckpoint(file);
  if (!c.ok()) return RefusedCheckpoint(c.error().message);
  const std::string who = fmt::format("checkpoint {}", file.string());
  auto spec = scenario::ParseScenario(c->scenario_text, file.string());
  if (!spec.ok())
    return RefusedCheckpoint(fmt::format("{}: its scenario no longer loads: {}", who, spec.error().message));
  // A scenario named beside the checkpoint is compared as the checkpoint ran it (its duration and
  // seed, which the first run may have set on the command line).
  bool other = false;
  if (expect) {
    scenario::FormationSpec e = *expect;
    e.duration_s = spec->duration_s;
    e.seed = spec->seed;
    other = scenario::WriteResolved(e) != c->scenario_text;
  }
  if (other || ScenarioHash(c->scenario_text, VehicleFiles(*spec)) != c->header.scenario_hash)
    return RefusedCheckpoint(
        fmt::format("{}: a checkpoint of another scenario (or its vehicle files changed since)", who));
  if (spec->timing.mode != scenario::TimingSpec::Mode::kLockstep)
    return RefusedCheckpoint(fmt::format("{}: not of a lockstep run", who));
  std::string process = ProcessOf(*c, *spec);
  if (process == "?")
    return RefusedCheckpoint(
        fmt::format("{}: written by a process that ran several spacecraft of a split run", who));
  return ResumePoint{std::move(*c), std::move(*spec), std::move(process)};
}

core::Status Restore(Simulation& sim, const Checkpoint& c, const std::string& process) {
  const fs::path journal = JournalOf(c.file, process);
  auto chunks = ReadJournal(journal, c.header.journal_bytes);
  if (!chunks.ok()) return RefusedCheckpoint(chunks.error().message);
  for (const auto& chunk : *chunks) {
    auto l = sim.LoadJournalChunk(chunk);
    if (!l.ok()) return RefusedCheckpoint(fmt::format("journal {}: {}", journal.string(), l.message()));
  }
  core::StateReader r(c.state);
  auto l = sim.Load(r);
  if (!l.ok()) return RefusedCheckpoint(fmt::format("{}: {}", c.file.string(), l.message()));
  std::printf("resumed from %s at %.3f s\n", c.file.string().c_str(), c.header.time.seconds());
  std::fflush(stdout);
  return {};
}

core::Result<std::unique_ptr<Checkpointing>> Checkpointing::Start(Simulation& sim,
                                                                  const scenario::FormationSpec& spec,
                                                                  const fs::path& checkpoints,
                                                                  const std::string& process,
                                                                  const Checkpoint* from) {
  std::unique_ptr<Checkpointing> c(new Checkpointing());
  c->sim_ = &sim;
  std::error_code ec;
  fs::create_directories(checkpoints, ec);
  if (ec) return core::Error{fmt::format("{}: cannot create: {}", checkpoints.string(), ec.message())};
  const fs::path journal = JournalPath(checkpoints, process);
  const std::uint64_t keep = from ? from->header.journal_bytes : 0;
  if (from) {
    const fs::path src = JournalOf(from->file, process);
    if (!fs::equivalent(src.parent_path(), checkpoints, ec)) {
      auto copied = CopyPrefix(src, journal, keep);
      if (!copied.ok()) return copied.error();
    }
  }
  auto j = Journal::Open(journal, keep);
  if (!j.ok()) return j.error();
  c->writer_.emplace(checkpoints, std::move(*j), process);
  c->cursor_ = sim.Cursor();
  c->ck_.scenario_text = from ? from->scenario_text : scenario::WriteResolved(spec);
  c->ck_.header.scenario_hash = ScenarioHash(c->ck_.scenario_text, VehicleFiles(spec));
  c->ck_.header.build_id = BuildId();
  c->ck_.local = sim.local();
  return c;
}

std::function<core::Status(core::SimTime)> Checkpointing::Function() {
  return [this](core::SimTime at) -> core::Status {
    ck_.header.time = at;
    ck_.fsw_images = sim_->SaveFswImages();
    core::StateWriter w;
    sim_->Save(w);
    ck_.state = std::move(w.bytes());
    return writer_->Write(sim_->JournalChunk(cursor_), ck_);
  };
}

}  // namespace fast::run
