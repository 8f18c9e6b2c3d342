// Test support for the critical-data-store tests (src/fast/rmem/cds_test.cc, cds_ppc_test.cc):
// the simulator's half of a lockstep cycle without a spacecraft. Each cycle i writes the SCLK
// register and a gyro sample that depend on i only, raises the interrupt, waits for the
// acknowledgement and collects what the flight program wrote: the wheel command block and the ISC
// messages it sent. A run can stop after any cycle, SaveImage() the block, and a fresh block that
// LoadImage()s it goes on with a fresh program instance from the next cycle. Test-only: it lives
// with the tests and is never installed. Needs FAST_SOURCE_DIR defined.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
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

// What the program wrote in one cycle.
struct CycleOutput {
  std::vector<std::uint8_t> wheels;                 // the whole command block, sequence word included
  std::vector<std::vector<std::uint8_t>> messages;  // ISC messages, each `to` (u32 BE) then the data
  bool operator==(const CycleOutput&) const = default;
};

class Driver {
 public:
  // A fresh block `/fast.cdsN.<tag>.rmem` of the test rig.
  explicit Driver(const std::string& tag) : name_(fmt::format("/fast.cds{}.{}.rmem", getpid(), tag)) {
    shm_unlink(name_.c_str());
    auto m = ReflectiveMemory::Create(Rig(), name_);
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

  // Cycles [from, to): inputs from the cycle number only, outputs appended to *out.
  void Run(int from, int to, std::vector<CycleOutput>* out) {
    const Block& gyro = *Rig().Find("gyro");
    const Block& wheels = *Rig().Find("wheels");
    std::vector<std::uint8_t> img(gyro.size, 0);
    std::vector<std::uint8_t> buf(Rig().mailboxes.slot_bytes);
    for (int i = from; i < to; ++i) {
      const std::int64_t tick = 10 * (i + 1);
      mem_->SetSclk(1'000'000'000 + tick * 1'000'000 + (i * i) % 7, tick);
      std::fill(img.begin(), img.end(), std::uint8_t{0});
      EncodeFieldInt(img.data(), *gyro.Find("count"), i + 1);
      EncodeFieldInt(img.data(), *gyro.Find("tick"), tick);
      EncodeField(img.data(), *gyro.Find("rate_x"), 0.01 * std::sin(0.1 * i));
      EncodeField(img.data(), *gyro.Find("rate_y"), -0.02 * std::cos(0.07 * i));
      EncodeField(img.data(), *gyro.Find("rate_z"), 0.001 * (i % 13) - 0.005);
      mem_->Write(gyro, img.data());
      const std::uint32_t irq = mem_->RaiseInterrupt();
      ASSERT_TRUE(mem_->WaitAck(irq, 20'000'000'000, WaitMode::kBlocking))
          << "cycle " << i << ": interrupt " << irq << " not acknowledged"
          << (fsw_ ? " (" + fsw_->Status() + ")" : std::string());
      CycleOutput o;
      o.wheels.resize(wheels.size);
      mem_->Read(wheels, o.wheels.data());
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
  std::string name_;
  std::unique_ptr<ReflectiveMemory> mem_;
  std::unique_ptr<FswInstance> fsw_;
};

// One uninterrupted run of n cycles of `launch`.
inline std::vector<CycleOutput> Uninterrupted(const FswLaunch& launch, int n, const std::string& tag) {
  Driver d(tag);
  std::vector<CycleOutput> out;
  d.StartFsw(launch);
  d.Run(0, n, &out);
  EXPECT_EQ(d.StopFsw(), 0);
  return out;
}

// Runs n cycles of `first`, saves the block, loads the image into a fresh block and runs m more
// cycles of `second` there; the outputs of both parts, and the image in *image.
inline std::vector<CycleOutput> Resumed(const FswLaunch& first, const FswLaunch& second, int n, int m,
                                        const std::string& tag, std::vector<std::uint8_t>* image = nullptr) {
  std::vector<CycleOutput> out;
  std::vector<std::uint8_t> img;
  {
    Driver a(tag + "a");
    a.StartFsw(first);
    a.Run(0, n, &out);
    img = a.mem().SaveImage();
    EXPECT_EQ(a.StopFsw(), 0);
  }
  const CdsHeader h = ReflectiveMemory::CdsOf(Rig(), img);
  EXPECT_TRUE(h.valid()) << "the CDS holds the state after cycle " << n;
  EXPECT_EQ(h.irq, static_cast<std::uint32_t>(n));
  Driver b(tag + "b");
  const core::Status s = b.mem().LoadImage(img);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(b.mem().counters().interrupts, static_cast<std::uint32_t>(n));
  EXPECT_EQ(b.mem().counters().acknowledged, static_cast<std::uint32_t>(n));
  EXPECT_TRUE(b.mem().cds().restore_pending());
  b.StartFsw(second);
  b.Run(n, n + m, &out);
  EXPECT_FALSE(b.mem().cds().restore_pending()) << "the program took the state";
  EXPECT_EQ(b.StopFsw(), 0);
  if (image != nullptr) *image = std::move(img);
  return out;
}

}  // namespace fast::rmem::cds_driver
