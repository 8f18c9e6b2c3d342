// Test support for the critical-data-store tests (src/fast/rmem/cds_test.cc, cds_ppc_test.cc):
// the simulator's half of a lockstep cycle without a spacecraft. Each cycle i writes the SCLK
// register and a sample in every sensor block that depend on i only, raises the interrupt, waits
// for the acknowledgement and collects what the flight program wrote: its command and telemetry
// blocks and the ISC messages it sent. A run can stop after any cycle, SaveImage() the block, and a fresh
// block that LoadImage()s it goes on with a fresh program instance from the next cycle. Test-only: it lives
// with the tests and is never installed. Needs FAST_SOURCE_DIR defined.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "fast/rmem/fsw_host.h"
#include "fast/rmem/interface_file.h"
#include "fast/rmem/memory.h"

namespace fast::rmem::cds_driver {

inline const Layout& Rig() {
  static const Layout l = [] {
    auto r = LoadInterface(FAST_SOURCE_DIR "/interfaces/test_rig.yaml");
    FAST_CHECK(r.ok(), "test_rig.yaml must load");
    return std::move(r).value();
  }();
  return l;
}

inline const Layout& Interface(const std::string& name) {
  static std::map<std::string, Layout> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    auto r = LoadInterface(FAST_SOURCE_DIR "/interfaces/" + name + ".yaml");
    FAST_CHECK(r.ok(), "interface must load");
    it = cache.emplace(name, std::move(r).value()).first;
  }
  return it->second;
}

// What the program wrote in one cycle.
struct CycleOutput {
  std::vector<std::vector<std::uint8_t>> blocks;    // every command and telemetry block, whole
  std::vector<std::vector<std::uint8_t>> messages;  // ISC messages, each `to` (u32 BE) then the data
  bool operator==(const CycleOutput&) const = default;
};

class Driver {
 public:
  // A fresh block `/fast.cdsN.<tag>.rmem` of `layout`.
  explicit Driver(const std::string& tag, const Layout& layout = Rig())
      : layout_(layout), name_(fmt::format("/fast.cds{}.{}.rmem", getpid(), tag)) {
    shm_unlink(name_.c_str());
    auto m = ReflectiveMemory::Create(layout_, name_);
    FAST_CHECK(m.ok(), "cds test block");
    mem_ = std::move(*m);
    mem_->SetRunState(RunState::kRunning);
  }
  ~Driver() { StopFsw(); }

  const std::string& name() const { return name_; }
  ReflectiveMemory& mem() { return *mem_; }

  // Starts the program, --block NAME added to its arguments.
  void StartFsw(FswLaunch launch) {
    launch.args.insert(launch.args.end(), {"--block", name_});
    auto f = FswInstance::Start(launch);
    ASSERT_TRUE(f.ok()) << f.error().message;
    fsw_ = std::move(*f);
  }
  // Ends the run for the program and waits for it; its exit code.
  int StopFsw() {
    if (!fsw_) return -1;
    mem_->Stop();
    EXPECT_TRUE(fsw_->Wait(20'000'000'000)) << "the program leaves when the run stops";
    const int code = fsw_->exit_code();
    fsw_.reset();
    return code;
  }
  FswInstance* fsw() { return fsw_.get(); }

  // Cycles [from, to), tick_ms apart: every sensor block gets a new sample whose values depend on
  // the cycle number only (counts i + 1, quaternion w parts near 1, other values small and
  // varying); the outputs are appended to *out.
  void Run(int from, int to, std::vector<CycleOutput>* out, int tick_ms = 10) {
    std::vector<std::uint8_t> img;
    std::vector<std::uint8_t> buf(std::max<std::uint32_t>(layout_.mailboxes.slot_bytes, 8));
    for (int i = from; i < to; ++i) {
      const std::int64_t tick = std::int64_t{tick_ms} * (i + 1);
      const std::int64_t sclk = 1'000'000'000 + tick * 1'000'000 + (i * i) % 7;
      mem_->SetSclk(sclk, tick);
      for (std::size_t bi = 0; bi < layout_.blocks.size(); ++bi) {
        const Block& b = layout_.blocks[bi];
        if (b.kind != BlockKind::kSensor) continue;
        img.assign(b.size, 0);
        for (std::size_t fi = 0; fi < b.fields.size(); ++fi) {
          const Field& f = b.fields[fi];
          if (f.map == "count") {
            EncodeFieldInt(img.data(), f, i + 1);
          } else if (f.map == "tick") {
            EncodeFieldInt(img.data(), f, tick);
          } else if (f.map == "sclk_ns") {
            EncodeFieldInt(img.data(), f, sclk - 3'000'000);
          } else if (IsInteger(f.type)) {
            EncodeFieldInt(img.data(), f, (i * 7 + static_cast<int>(fi)) % 100);
          } else if (f.map.ends_with(".w")) {
            EncodeField(img.data(), f, 0.999 + 0.0005 * std::sin(0.03 * i));
          } else {
            EncodeField(
                img.data(), f,
                0.02 * std::sin(0.1 * i + 0.7 * static_cast<double>(fi) + 1.3 * static_cast<double>(bi)));
          }
        }
        mem_->Write(b, img.data());
      }
      const std::uint32_t irq = mem_->RaiseInterrupt();
      bool acked = false;
      for (int slice = 0; slice < 200 && !acked; ++slice) {
        acked = mem_->WaitAck(irq, 100'000'000, WaitMode::kBlocking);
        if (!acked && fsw_ && fsw_->Exited()) break;  // it left: no use waiting
      }
      ASSERT_TRUE(acked) << "cycle " << i << ": interrupt " << irq << " not acknowledged"
                         << (fsw_ ? " (" + fsw_->Status() + ")" : std::string());
      CycleOutput o;
      for (const Block& b : layout_.blocks) {
        if (b.kind == BlockKind::kSensor) continue;
        o.blocks.emplace_back(b.size);
        mem_->Read(b, o.blocks.back().data());
      }
      MailboxMessage m;
      while (mem_->PopFromFsw(&m, buf.data())) {
        std::vector<std::uint8_t> msg(4 + m.size);
        StoreBe32(msg.data(), m.to);
        std::copy(m.data, m.data + m.size, msg.begin() + 4);
        o.messages.push_back(std::move(msg));
      }
      out->push_back(std::move(o));
    }
  }

 private:
  const Layout& layout_;
  std::string name_;
  std::unique_ptr<ReflectiveMemory> mem_;
  std::unique_ptr<FswInstance> fsw_;
};

// One uninterrupted run of n cycles of `launch`.
inline std::vector<CycleOutput> Uninterrupted(const FswLaunch& launch, int n, const std::string& tag,
                                              const Layout& layout = Rig(), int tick_ms = 10) {
  Driver d(tag, layout);
  std::vector<CycleOutput> out;
  d.StartFsw(launch);
  d.Run(0, n, &out, tick_ms);
  EXPECT_EQ(d.StopFsw(), 0);
  return out;
}

// Runs n cycles of `first`, saves the block, loads the image into a fresh block and runs m more
// cycles of `second` there; the outputs of both parts, and the image in *image.
inline std::vector<CycleOutput> Resumed(const FswLaunch& first, const FswLaunch& second, int n, int m,
                                        const std::string& tag, std::vector<std::uint8_t>* image = nullptr,
                                        const Layout& layout = Rig(), int tick_ms = 10) {
  std::vector<CycleOutput> out;
  std::vector<std::uint8_t> img;
  {
    Driver a(tag + "a", layout);
    a.StartFsw(first);
    a.Run(0, n, &out, tick_ms);
    img = a.mem().SaveImage();
    EXPECT_EQ(a.StopFsw(), 0);
  }
  const CdsHeader h = ReflectiveMemory::CdsOf(layout, img);
  EXPECT_TRUE(h.valid()) << "the CDS holds the state after cycle " << n;
  EXPECT_EQ(h.irq, static_cast<std::uint32_t>(n));
  Driver b(tag + "b", layout);
  const core::Status s = b.mem().LoadImage(img);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(b.mem().counters().interrupts, static_cast<std::uint32_t>(n));
  EXPECT_EQ(b.mem().counters().acknowledged, static_cast<std::uint32_t>(n));
  EXPECT_TRUE(b.mem().cds().restore_pending());
  b.StartFsw(second);
  b.Run(n, n + m, &out, tick_ms);
  EXPECT_FALSE(b.mem().cds().restore_pending()) << "the program took the state";
  EXPECT_EQ(b.StopFsw(), 0);
  if (image != nullptr) *image = std::move(img);
  return out;
}

}  // namespace fast::rmem::cds_driver
