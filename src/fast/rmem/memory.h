// The simulator's side of a reflective-memory block (paper Sections II.B and IV.A): a POSIX
// shared-memory object laid out by an interface file (layout.h), created owner-only by the
// simulation and opened by the flight software through the HAL (fsw/hal/fsw_hal.h).
//
// Creation: shm_open(O_CREAT | O_EXCL, 0600), fchmod 0600 whatever the umask, ftruncate, header.
// When the name exists, the block's owner pid (and its start time, against pid reuse) decides: a
// block of a live process is refused ("... is in use by live process 123"); a block whose owner is
// gone is removed, reported, and created anew. Before creating, every /dev/shm/fast.*.rmem block that is ours
// (this uid, mode 0600, our magic and version) and whose owner is gone is removed
// (ReclaimStaleBlocks): a run killed by SIGKILL leaves its blocks, the next run takes them away. Opening
// checks, in order and with these messages (NAME is the object's name):
//   reflective memory 'NAME': owned by uid U (expected U2)
//   reflective memory 'NAME': mode 0644 (expected 0600)
//   reflective memory 'NAME': size 4096 bytes (expected 16384)        (the object's real size)
//   reflective memory 'NAME': bad magic 0x12345678 (expected 0x524d454d)
//   reflective memory 'NAME': version 2 (expected 1)
//   reflective memory 'NAME': header size 4096 bytes (expected 16384)
//   reflective memory 'NAME': layout hash 0x... (expected 0x...): built from another interface file
// The HAL checks the same with the same messages.
//
// Concurrency: one simulator thread uses a ReflectiveMemory; the flight software is the other party.
// Register blocks are single-writer sequence locks over 32-bit big-endian words (a 32-bit PowerPC
// reads them the same way); the interrupt and acknowledgement counters are futex words holding
// big-endian values (the kernel compares raw bytes, so each side passes the raw word it loaded).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"
#include "fast/rmem/layout.h"

namespace fast::rmem {

enum class WaitMode { kBlocking, kSpin };

// "/fast.<run_id>.<spacecraft>.rmem"; both parts from [A-Za-z0-9_-], at most 64 characters each.
core::Result<std::string> BlockName(std::string_view run_id, std::string_view spacecraft);

// Removes every /dev/shm/fast.*.rmem block that passes the uid, mode, magic and version checks
// below and whose owner process (pid and start time, so a reused pid is not mistaken for it) is
// gone; a live owner's block, a block being created (no magic yet) and anything not ours are left.
// Returns what it removed. Create calls it.
struct StaleBlock {
  std::string name;   // "/fast.<run>.<spacecraft>.rmem"
  int owner_pid = 0;  // the dead owner
};
std::vector<StaleBlock> ReclaimStaleBlocks();

// An ISC message in a mailbox slot.
struct MailboxMessage {
  std::uint32_t from = 0, to = 0;
  std::int64_t sclk_ns = 0;     // the sender's SCLK time tag
  std::int64_t rx_sclk_ns = 0;  // to the FSW: the receiver's SCLK at arrival
  std::uint32_t size = 0;
  const std::uint8_t* data = nullptr;  // into the caller's buffer (Pop) or the sender's (Push)
};

// The counters of the system region (they live in the block, so an image carries them).
struct BlockCounters {
  std::uint32_t interrupts = 0;             // RTIs raised (the irq word)
  std::uint32_t acknowledged = 0;           // the last RTI the FSW acknowledged
  std::uint32_t fsw_overruns = 0;           // RTIs the FSW skipped (its HAL counts them)
  std::int64_t sclk_ns = 0, sclk_tick = 0;  // the SCLK register
};

// The header of the CDS region (layout.h, namespace cds).
struct CdsHeader {
  std::uint32_t seq = 0, flags = 0, bytes = 0;
  std::uint64_t description_hash = 0;
  std::uint32_t irq = 0;  // the interrupt whose cycle the stored state ends
  bool valid() const { return (flags & cds::kValid) != 0 && seq % 2 == 0; }
  bool restore_pending() const { return (flags & cds::kRestorePending) != 0; }
};

class ReflectiveMemory {
 public:
  // Creates the block `name` for `layout` (validated), owner-only; header written, run state
  // kCreating. Stale blocks of dead runs (this name's and any other, ReclaimStaleBlocks) are removed
  // first; `*report` says so of this name's (else it is cleared). The creator unlinks the name when
  // destroyed.
  static core::Result<std::unique_ptr<ReflectiveMemory>> Create(const Layout& layout, const std::string& name,
                                                                std::string* report = nullptr);
  // Opens an existing block with every check above (a second simulator-side view, tools, tests).
  static core::Result<std::unique_ptr<ReflectiveMemory>> Open(const Layout& layout, const std::string& name);
  ~ReflectiveMemory();
  ReflectiveMemory(const ReflectiveMemory&) = delete;
  ReflectiveMemory& operator=(const ReflectiveMemory&) = delete;

  const std::string& name() const { return name_; }
  const Layout& layout() const { return layout_; }
  std::uint8_t* base() const { return base_; }
  bool creator() const { return creator_; }

  // ---- system registers
  void SetRunState(RunState s);
  RunState run_state() const;
  // Ends the run for the flight software: run state kStopped, then an interrupt so a waiting FSW
  // wakes and its HAL returns the stop indication.
  void Stop();
  // The SCLK register (1 ms) and the tick, under the SCLK block's sequence lock.
  void SetSclk(std::int64_t sclk_ns, std::int64_t tick);
  // Raises the RTI: increments the interrupt counter and wakes a waiting FSW. Returns its number.
  std::uint32_t RaiseInterrupt();
  std::uint32_t interrupts() const;
  std::uint32_t acknowledged() const;
  std::uint32_t fsw_pid() const;
  std::uint32_t fsw_overruns() const;
  // Waits until the FSW has acknowledged RTI `irq` (or a later one), at most timeout_ns; blocking
  // (futex) or spinning. Returns whether it was acknowledged.
  bool WaitAck(std::uint32_t irq, std::int64_t timeout_ns, WaitMode mode) const;

  // ---- register blocks (b must be one of layout().blocks)
  // Publishes `payload` (b.size bytes, big-endian fields; bytes [0, 8) are ignored) under b's
  // sequence lock. The simulator writes sensor blocks; command blocks belong to the FSW.
  void Write(const Block& b, const std::uint8_t* payload);
  // Copies b (b.size bytes, sequence word included) into `out`, never torn; returns the retries.
  int Read(const Block& b, std::uint8_t* out) const;

  // ---- mailboxes (no-ops returning false when the layout has none)
  // Queues a message for the FSW; false if the ring is full or the message too large.
  bool PushToFsw(const MailboxMessage& m);
  // Takes the FSW's next message into buf (layout().mailboxes.slot_bytes); false when empty.
  bool PopFromFsw(MailboxMessage* m, std::uint8_t* buf);

  // ---- images: the block's state between ticks, for a checkpoint of the run
  // A copy of the whole block (layout().size bytes): the SCLK register, the interrupt,
  // acknowledgement and overrun counters, every register block, the mailboxes and the CDS, each
  // block and the CDS copied under its sequence lock. The identity and owner fields (magic,
  // version, owner pid and start time, FSW pid) and the transient words (run state, waiting
  // flags) read as zero; the layout hash, size and region geometry are kept. Take it between
  // ticks, once the FSW has acknowledged the tick's interrupt: the CDS then holds the FSW's state
  // after that cycle (fsw_ack saves it before acknowledging).
  std::vector<std::uint8_t> SaveImage() const;
  // Writes an image of SaveImage into this block, which must be fresh (no flight program has
  // opened it: fsw_pid() == 0), and marks the CDS restore-pending when the image holds a saved
  // state. Size and layout hash are checked:
  //   reflective memory 'NAME': image of 100 bytes (expected 4096)
  //   reflective memory 'NAME': image layout hash 0x... (expected 0x...): taken from another interface
  //   reflective memory 'NAME': flight software (pid 123) has opened the block: load the image first
  // The counters continue from the image: interrupts(), acknowledged(), fsw_overruns() and
  // counters() return the image's, the next RaiseInterrupt() is interrupts() + 1, and a program
  // started on the block (fsw_open) takes the acknowledgement counter as its baseline, so its
  // first fsw_wait_interrupt returns that next interrupt (with an image taken after the
  // acknowledgement, as above) and its first call to fsw_cds_restore reads its state back. The
  // simulator's own per-tick bookkeeping (the bridge's last interrupt, sensor sample counts) is
  // its to restore; the sensor blocks in the image carry the counts the FSW last saw.
  core::Status LoadImage(std::span<const std::uint8_t> image);
  BlockCounters counters() const;
  // The CDS header (all zero when the layout has no CDS region), and the same from an image.
  CdsHeader cds() const;
  static CdsHeader CdsOf(const Layout& layout, std::span<const std::uint8_t> image);

  // ---- raw big-endian registers at absolute offsets (tools and the byte-order test)
  void WriteU32(std::uint32_t offset, std::uint32_t v);
  std::uint32_t ReadU32(std::uint32_t offset) const;

 private:
  ReflectiveMemory(Layout layout, std::string name, std::uint8_t* base, std::size_t bytes, bool creator);
  Layout layout_;
  std::string name_;
  std::uint8_t* base_;
  std::size_t bytes_;
  bool creator_;
};

// ---- big-endian codecs (no alignment assumed; compilers fold them into a load and a byte swap)
inline std::uint32_t LoadBe32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 |
         std::uint32_t{p[3]};
}
inline std::uint64_t LoadBe64(const std::uint8_t* p) {
  return std::uint64_t{LoadBe32(p)} << 32 | LoadBe32(p + 4);
}
inline void StoreBe32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}
inline void StoreBe64(std::uint8_t* p, std::uint64_t v) {
  StoreBe32(p, static_cast<std::uint32_t>(v >> 32));
  StoreBe32(p + 4, static_cast<std::uint32_t>(v));
}

// A field of a block image (b.size bytes) as a double or an integer, with its lsb applied:
// integers are stored round(value / lsb) (value itself without lsb), saturated to the type's range.
void EncodeField(std::uint8_t* block_image, const Field& f, double value);
void EncodeFieldInt(std::uint8_t* block_image, const Field& f, std::int64_t value);
double DecodeField(const std::uint8_t* block_image, const Field& f);
std::int64_t DecodeFieldInt(const std::uint8_t* block_image, const Field& f);

}  // namespace fast::rmem
