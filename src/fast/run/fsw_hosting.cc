#include "fast/run/fsw_hosting.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <system_error>

#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/rmem/memory.h"
#include "fast/spacecraft/rmem_bridge.h"
#include "fsw_registry.h"

#ifndef FAST_INTERFACES_DIR
#define FAST_INTERFACES_DIR ""
#endif
// The build's PowerPC flight software and emulator (cmake/FswPpc.cmake); FAST_FSW_PPC_BUILT is 1
// when this build made it.
#ifndef FAST_FSW_PPC_PROGRAM
#define FAST_FSW_PPC_PROGRAM ""
#endif
#ifndef FAST_FSW_PPC_BUILT
#define FAST_FSW_PPC_BUILT 0
#endif
#ifndef FAST_QEMU_PPC
#define FAST_QEMU_PPC ""
#endif

namespace fast::run {
namespace fs = std::filesystem;

struct FswHost::Entry {
  std::string program;
  std::vector<std::string> args;
  std::unique_ptr<rmem::ReflectiveMemory> mem;
  std::unique_ptr<spacecraft::RmemBridge> bridge;
  std::unique_ptr<rmem::FswInstance> instance;
  std::vector<FswEvent> events;
  spacecraft::Spacecraft* sc = nullptr;
};

namespace {

std::string Triple(const math::Vec3& v) {
  return fmt::format("{},{},{}", v.x(), v.y(), v.z());
}

// A parameter value as one command-line word.
core::Result<std::string> Word(const scenario::Tree& t, const std::string& key) {
  using K = scenario::Tree::Kind;
  if (t.kind == K::kScalar) return t.scalar;
  if (t.kind == K::kSequence) {
    std::string s;
    for (const auto& item : t.items) {
      if (item.kind != K::kScalar)
        return core::Error{
            fmt::format("{}:{}:{}: key 'fsw.parameters.{}': expected a list of numbers or words", item.file,
                        item.line, item.column, key)};
      if (!s.empty()) s += ',';
      s += item.scalar;
    }
    return s;
  }
  return core::Error{
      fmt::format("{}:{}:{}: key 'fsw.parameters.{}': expected a number, a word or a list of them", t.file,
                  t.line, t.column, key)};
}

// interfaces/<name>.yaml next to the vehicle files, or the build's.
core::Result<fs::path> InterfaceFile(const scenario::SpacecraftSpec& s, const FswHostOptions& o,
                                     std::string* name) {
  std::vector<std::string> names;
  if (!s.fsw.interface.empty()) {
    names.push_back(s.fsw.interface);
  } else {
    names.push_back(s.vehicle->name);
    if (auto u = s.vehicle->name.find('_'); u != std::string::npos)
      names.push_back(s.vehicle->name.substr(0, u));
  }
  std::vector<fs::path> dirs;
  if (!o.interfaces_dir.empty()) dirs.push_back(o.interfaces_dir);
  dirs.push_back(fs::path(s.vehicle_file).parent_path().parent_path() / "interfaces");
  if (std::string(FAST_INTERFACES_DIR).size()) dirs.emplace_back(FAST_INTERFACES_DIR);
  std::string tried;
  for (const auto& n : names)
    for (const auto& d : dirs) {
      const fs::path p = d / (n + ".yaml");
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) {
        *name = n;
        return p;
      }
      if (!tried.empty()) tried += ", ";
      tried += p.string();
    }
  return core::Error{
      fmt::format("spacecraft '{}': no reflective-memory interface for vehicle '{}' (tried {})", s.name,
                  s.vehicle->name, tried)};
}

// An executable file named `name` in a folder of PATH, or "".
fs::path OnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin";
  for (std::size_t at = 0; at <= dirs.size();) {
    const std::size_t end = std::min(dirs.find(':', at), dirs.size());
    const fs::path p = fs::path(dirs.substr(at, end - at)) / name;
    if (end > at && ::access(p.c_str(), X_OK) == 0) return p;
    at = end + 1;
  }
  return {};
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

}  // namespace

core::Result<FswPpcTools> FindFswPpcTools(const FswHostOptions& o) {
  FswPpcTools t;
  t.program = !o.ppc_program.empty() ? o.ppc_program : fs::path(Env("FAST_FSW_PPC"));
  if (t.program.empty()) t.program = FAST_FSW_PPC_PROGRAM;
  if (t.program.empty() || ::access(t.program.c_str(), X_OK) != 0) {
    const char* why =
        FAST_FSW_PPC_BUILT
            ? "build it: cmake --build BUILD_DIR"
            : "this build has no PowerPC flight software: install the cross compiler "
              "(scripts/setup: gcc-powerpc-linux-gnu, libc6-dev-powerpc-cross) and configure again";
    return core::Error{
        fmt::format("flight software for arch ppc: no PowerPC flight-software binary{} ({}; or name one with "
                    "FAST_FSW_PPC)",
                    t.program.empty() ? std::string() : " at " + t.program.string(), why)};
  }
  t.qemu = !o.qemu_ppc.empty() ? o.qemu_ppc : fs::path(Env("FAST_QEMU_PPC"));
  if (t.qemu.empty() && ::access(FAST_QEMU_PPC, X_OK) == 0) t.qemu = FAST_QEMU_PPC;
  if (t.qemu.empty()) t.qemu = OnPath("qemu-ppc");
  if (t.qemu.empty() || ::access(t.qemu.c_str(), X_OK) != 0)
    return core::Error{fmt::format(
        "flight software for arch ppc: no qemu-ppc{} (install qemu-user: scripts/setup; or name it with "
        "FAST_QEMU_PPC)",
        t.qemu.empty() ? std::string(" on PATH") : " at " + t.qemu.string())};
  return t;
}

std::vector<std::string> FswPpcCommand(const FswPpcTools& t, const std::string& program,
                                       const std::vector<std::string>& args) {
  // -cpu 750: the paper's flight processor, and what the binary is built for (-mcpu=750).
  std::vector<std::string> c = {t.qemu.string(), "-cpu", "750", t.program.string(), program};
  c.insert(c.end(), args.begin(), args.end());
  return c;
}

core::Result<std::vector<std::string>> FswArguments(const scenario::FormationSpec& spec, int i,
                                                    const std::string& block, const std::string& interface) {
  const auto& s = spec.spacecraft.at(static_cast<std::size_t>(i));
  std::vector<std::string> a = {"--block",     block,
                                "--interface", interface,
                                "--id",        std::to_string(s.id),
                                "--count",     std::to_string(spec.spacecraft.size()),
                                "--rti-hz",    fmt::format("{}", 1000.0 / spec.timing.rti_divider)};
  const auto& f = spec.formation;
  if (f.present) {
    a.insert(a.end(), {"--leader", std::to_string(spec.spacecraft[static_cast<std::size_t>(f.leader)].id),
                       "--centre", Triple(f.centre_m)});
    for (std::size_t k = 0; k < f.slots.size(); ++k)
      a.insert(a.end(), {"--slot", fmt::format("{}:{}", spec.spacecraft[k].id, Triple(f.slots[k]))});
    for (const auto& m : f.manoeuvres) {
      std::string w;
      if (m.kind == scenario::ManoeuvreSpec::Kind::kRotate) {
        w = fmt::format("rotate:{}:{}:{}", m.at_s, m.duration_s, m.angle_deg);
      } else {
        w = fmt::format("reconfigure:{}:{}:", m.at_s, m.duration_s);
        for (std::size_t k = 0; k < m.slots.size(); ++k) {
          if (k > 0) w += ',';
          w += Triple(m.slots[k]);
        }
      }
      a.insert(a.end(), {"--manoeuvre", w});
    }
  }
  for (const auto& [task, div] : s.fsw.rate_dividers)
    a.insert(a.end(), {"--rate", fmt::format("{}:{}", task, 1000.0 / div)});
  if (s.fsw.parameters.kind == scenario::Tree::Kind::kMap) {
    for (const auto& [k, v] : s.fsw.parameters.map) {
      auto w = Word(v, k);
      if (!w.ok()) return w.error();
      a.insert(a.end(), {"--" + k, *w});
    }
  } else if (s.fsw.parameters.kind != scenario::Tree::Kind::kNull) {
    const auto& t = s.fsw.parameters;
    return core::Error{fmt::format("{}:{}:{}: key 'spacecraft[{}].fsw.parameters': expected a mapping",
                                   t.file, t.line, t.column, i)};
  }
  return a;
}

core::Result<std::unique_ptr<FswHost>> FswHost::Start(const scenario::FormationSpec& spec,
                                                      std::vector<spacecraft::Spacecraft*> sc,
                                                      const FswHostOptions& o) {
  std::unique_ptr<FswHost> h(new FswHost());
  h->entries_.resize(sc.size());
  for (std::size_t i = 0; i < sc.size(); ++i) {
    const auto& s = spec.spacecraft[i];
    if (s.fsw.program.empty() || sc[i] == nullptr) continue;  // none, or run by another process
    const bool ppc = s.fsw.arch == scenario::FswSpec::Arch::kPpc;
    FswPpcTools tools;
    if (ppc) {
      auto t = FindFswPpcTools(o);
      if (!t.ok()) return core::Error{fmt::format("spacecraft '{}': {}", s.name, t.error().message)};
      tools = *t;
    }
    // PowerPC flight software is always a process (the emulator's).
    const bool process = ppc || o.force_processes || s.fsw.host == scenario::FswSpec::Host::kProcess;
    const fsw_entry entry = fsw_find_program(s.fsw.program.c_str());
    if (entry == nullptr) {
      std::string known;
      for (unsigned k = 0; fsw_program_name(k) != nullptr; ++k) {
        if (k > 0) known += ", ";
        known += fsw_program_name(k);
      }
      return core::Error{
          fmt::format("spacecraft '{}': unknown flight-software program '{}' (this build has: {})", s.name,
                      s.fsw.program, known)};
    }
    if (process && !ppc && o.process_host.empty())
      return core::Error{
          fmt::format("spacecraft '{}': flight software as a process needs the fast executable", s.name)};
    auto e = std::make_unique<Entry>();
    e->sc = sc[i];
    e->program = s.fsw.program;
    std::string iface;
    auto file = InterfaceFile(s, o, &iface);
    if (!file.ok()) return file.error();
    auto layout = rmem::LoadInterface(file->string());
    if (!layout.ok()) return layout.error();
    auto block = rmem::BlockName(o.run_id, s.name);
    if (!block.ok()) return block.error();
    std::string report;
    auto mem = rmem::ReflectiveMemory::Create(*layout, *block, &report);
    if (!mem.ok()) return mem.error();
    e->mem = std::move(*mem);
    if (o.restore_images && i < o.restore_images->size() && !(*o.restore_images)[i].empty()) {
      auto loaded = e->mem->LoadImage((*o.restore_images)[i]);
      if (!loaded.ok())
        return core::Error{fmt::format("spacecraft '{}': the checkpoint's flight-software block: {}", s.name,
                                       loaded.message())};
    }
    auto args = FswArguments(spec, static_cast<int>(i), *block, iface);
    if (!args.ok()) return args.error();
    e->args = *args;

    spacecraft::RmemBridgeOptions bo;
    bo.fsw_name = s.fsw.program;
    bo.lockstep = o.lockstep;
    Entry* ep = e.get();
    bo.fsw_status = [ep] { return ep->instance ? ep->instance->Status() : std::string(); };
    bo.report = [ep](const std::string& m) {
      ep->events.push_back({ep->sc->next_true_time().ns, "fsw_lost", m});
      std::fprintf(stderr, "%s\n", m.c_str());
    };
    auto bridge = spacecraft::RmemBridge::Attach(*sc[i], *e->mem, bo);
    if (!bridge.ok()) return bridge.error();
    e->bridge = std::move(*bridge);

    rmem::FswLaunch launch;
    launch.name = s.fsw.program;
    if (ppc) {
      launch.mode = rmem::FswMode::kProcess;
      auto c = FswPpcCommand(tools, s.fsw.program, e->args);
      launch.program = c.front();
      launch.args.assign(c.begin() + 1, c.end());
    } else if (process) {
      launch.mode = rmem::FswMode::kProcess;
      launch.program = o.process_host;
      launch.args = {"fsw", s.fsw.program};
      launch.args.insert(launch.args.end(), e->args.begin(), e->args.end());
    } else {
      launch.mode = rmem::FswMode::kThread;
      launch.entry = entry;
      launch.args = e->args;
    }
    auto inst = rmem::FswInstance::Start(launch);
    if (!inst.ok()) return inst.error();
    e->instance = std::move(*inst);
    h->entries_[i] = std::move(e);
  }
  return h;
}

std::vector<std::vector<std::uint8_t>> FswHost::SaveImages() const {
  std::vector<std::vector<std::uint8_t>> images(entries_.size());
  for (std::size_t i = 0; i < entries_.size(); ++i)
    if (entries_[i]) images[i] = entries_[i]->mem->SaveImage();
  return images;
}

void FswHost::Save(core::StateWriter& w) const {
  w.Tag("FSWH", "");
  w.Put<std::uint64_t>(entries_.size());
  for (const auto& e : entries_) {
    w.Put<std::uint8_t>(e ? 1 : 0);
    if (!e) continue;
    e->bridge->Save(w);
    w.Put<std::uint64_t>(e->events.size());
    for (const auto& ev : e->events) {
      w.Put(ev.true_ns);
      w.PutString(ev.kind);
      w.PutString(ev.message);
    }
  }
}

void FswHost::Load(core::StateReader& r) {
  if (!r.Expect("FSWH", "")) return;
  if (r.Get<std::uint64_t>() != entries_.size()) {
    r.Fail("flight software: saved for another number of spacecraft");
    return;
  }
  for (std::size_t i = 0; i < entries_.size() && r.ok(); ++i) {
    const bool has = r.Get<std::uint8_t>() != 0;
    if (r.ok() && has != (entries_[i] != nullptr)) {
      r.Fail(fmt::format("flight software: spacecraft {} {} flight software when saved", i,
                         has ? "had" : "had no"));
      return;
    }
    if (!has) continue;
    Entry& e = *entries_[i];
    e.bridge->Load(r);
    const auto n = r.Get<std::uint64_t>();
    if (!r.ok() || n > r.remaining()) {
      r.Fail(fmt::format("flight software of '{}': {} events", e.sc->name(), n));
      return;
    }
    e.events.clear();
    for (std::uint64_t k = 0; k < n && r.ok(); ++k) {
      FswEvent ev;
      r.Get(ev.true_ns);
      ev.kind = r.GetString();
      ev.message = r.GetString();
      e.events.push_back(std::move(ev));
    }
  }
}

void FswHost::Stop() {
  if (stopped_) return;
  stopped_ = true;
  for (auto& e : entries_)
    if (e) e->bridge->Stop();
  for (auto& e : entries_)
    if (e && e->instance) {
      if (!e->instance->Wait(2'000'000'000)) e->instance->Signal(9);
      e->instance.reset();
    }
}

FswHost::~FswHost() {
  Stop();
}

bool FswHost::hosts(int i) const {
  return entries_.at(static_cast<std::size_t>(i)) != nullptr;
}

std::int64_t FswHost::missed_interrupts(int i) const {
  const auto& e = entries_.at(static_cast<std::size_t>(i));
  return e ? e->bridge->fsw_missed_interrupts() : 0;
}

const std::vector<FswEvent>& FswHost::events(int i) const {
  static const std::vector<FswEvent> kNone;
  const auto& e = entries_.at(static_cast<std::size_t>(i));
  return e ? e->events : kNone;
}

}  // namespace fast::run
